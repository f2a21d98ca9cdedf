"""The truth sidecar of a synthetic sequence: ``<parent>/<folder name>.truth.npz``.

It holds what a real recording does not: the true pose and velocity at IMU rate and, per
GPR trace, where it was taken, the noise-free echo energy of the reflectors under the
antenna and the local wave speed. Evaluation and labelling may read it; the localization
nodes never do. The file is written byte-for-byte deterministically (fixed zip entry
times), so the same simulation always gives the same file.
"""

from __future__ import annotations

import dataclasses
import io
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpr_sim.errors import TruthError

SUFFIX = ".truth.npz"


@dataclass(frozen=True, eq=False)
class Truth:
    """Ground truth of one sequence. Arrays at IMU rate have M rows, per-trace arrays N rows.

    Body frame FLU, world frame ENU-like (the total station's), stamps int64 ns.
    """

    site: str
    seed: int
    t_ns: np.ndarray
    """(M,) the IMU stamps."""
    p_world_m: np.ndarray
    """(M, 3) body origin (IMU, GPR antenna centre, wheel) in the world."""
    quat_xyzw: np.ndarray
    """(M, 4) R_world_body as x y z w (ROS order)."""
    v_world_mps: np.ndarray
    """(M, 3)."""
    v_body_mps: np.ndarray
    """(M, 3) velocity in the body frame (y and z are zero: the cart does not skid)."""
    omega_body_radps: np.ndarray
    """(M, 3) true angular rate."""
    dist_m: np.ndarray
    """(M,) signed distance along the path (backward passes count down)."""
    gyro_bias_radps: np.ndarray
    """(M, 3) the IMU's true gyro bias."""
    accel_bias_mps2: np.ndarray
    """(M, 3) the IMU's true accelerometer bias."""
    trace_t_ns: np.ndarray
    """(N,) the GPR stamps."""
    trace_p_world_m: np.ndarray
    """(N, 3) antenna position per trace."""
    trace_dist_m: np.ndarray
    """(N,) signed path distance per trace."""
    trace_abs_dist_m: np.ndarray
    """(N,) distance travelled per trace (non-decreasing)."""
    trace_reflector_energy: np.ndarray
    """(N,) noise-free echo energy of points, lines and rebar under the antenna, counts^2."""
    trace_interface_energy: np.ndarray
    """(N,) noise-free echo energy of the planar interfaces, counts^2."""
    trace_wave_speed_mpns: np.ndarray
    """(N,) local wave speed, m/ns."""
    noise_sigma_counts: float
    """Std of the white noise of every sample."""
    wave_speed_mean_mpns: float
    """The site's mean wave speed."""
    rebar_spacing_m: float
    """The rebar spacing of the sequence (NaN at sites without rebar)."""
    wheel_scale_error: float
    """Wheel-radius error: the encoder reads rolled distance / (1 + error)."""
    wheel_slip_spans_ns: np.ndarray
    """(S, 2) start and end stamps of the slip episodes."""
    ts_dropout_spans_ns: np.ndarray
    """(D, 2) start and end stamps of the total-station dropout episodes."""
    prism_lever_body_m: np.ndarray
    """(3,) prism position in the body frame."""
    imu_yaw_offset_rad: float
    """Heading of the IMU orientation output minus the true heading (its 'north')."""


def truth_path(folder: str | Path) -> Path:
    """The sidecar path that belongs to a sequence folder."""
    folder = Path(folder)
    return folder.parent / (folder.name + SUFFIX)


def save_truth(truth: Truth, path: str | Path) -> Path:
    """Write ``truth`` as an npz (loadable with ``numpy.load``), deterministically."""
    path = Path(path)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for f in dataclasses.fields(truth):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(getattr(truth, f.name)), allow_pickle=False)
            info = zipfile.ZipInfo(f.name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())
    return path


def load_truth(path_or_folder: str | Path) -> Truth:
    """Read a sidecar, given its path or the sequence folder it belongs to."""
    path = Path(path_or_folder)
    if path.is_dir():
        path = truth_path(path)
    if not path.is_file():
        raise TruthError(f"{path}: no truth sidecar (only synthetic sequences have one)")
    kwargs = {}
    with np.load(path, allow_pickle=False) as data:
        for f in dataclasses.fields(Truth):
            if f.name not in data.files:
                raise TruthError(f"{path}: field {f.name!r} is missing")
            value = data[f.name]
            if value.ndim == 0:
                value = value.item()
            kwargs[f.name] = value
    return Truth(**kwargs)
