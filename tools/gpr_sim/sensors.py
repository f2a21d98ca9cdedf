"""IMU, wheel encoder and total station from the true motion, with the CMU rig's errors.

- IMU (200 Hz): specific force ``R_world_body^T (a_world + g e_z)`` (FLU; REP-145: +g on z at
  rest) and angular rate, plus Xsens MTi-30 white noise (density x sqrt(rate)) and bias
  random walks starting from a small random bias. The orientation columns (w x y z) are the
  true orientation seen through an Xsens-like filter: the heading is referenced to the
  IMU's own north (a constant, unknown offset from the world's x axis) and all three angles
  carry slowly varying errors.
- Wheel encoder (50 Hz): cumulative signed distance of a wheel at the body origin, read
  through a wheel radius that is wrong by a few percent for the whole sequence, with slip
  episodes (the wheel skids and registers 10-40 % less motion) and 1024 counts per turn.
- Total station (5 Hz): the prism (above the body origin) with mm-level noise, losing
  sight of it in episodes of 1-6 s and dropping single measurements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bag_convert.tables import ImuTable, TotalStationTable, WheelTable
from gpr_sim.config import SimConfig
from gpr_sim.processes import episodes, in_episodes, ou_process, random_walk
from gpr_sim.trajectory import DT_FINE_S, Trajectory


def sample_stamps_ns(
    rng: np.random.Generator,
    *,
    start_ns: int,
    duration_s: float,
    rate_hz: float,
    jitter_s: float,
    drop_prob: float = 0.0,
) -> np.ndarray:
    """Strictly increasing int64 stamps of a clocked sensor in [start, start + duration) (N,).

    A random phase, uniform jitter (kept below 40 % of the period) and random losses.
    """
    period = 1.0 / rate_hz
    jitter = min(jitter_s, 0.4 * period)
    n = int(np.floor(duration_s * rate_hz))
    t = rng.uniform(0.0, period) + np.arange(n) * period + rng.uniform(-jitter, jitter, n)
    keep = (t >= 0.0) & (t < duration_s) & (rng.random(n) >= drop_prob)
    return start_ns + np.rint(t[keep] * 1e9).astype(np.int64)


def rel_seconds(t_ns: np.ndarray, start_ns: int) -> np.ndarray:
    """Seconds since the start, (N,) float64 (exact to well below a nanosecond for hours)."""
    return (np.asarray(t_ns, dtype=np.int64) - start_ns) / 1e9


def quat_wxyz_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions w x y z (w >= 0) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    q = np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )
    return np.where(q[:, :1] < 0, -q, q)


@dataclass(frozen=True, eq=False)
class ImuSim:
    """The IMU table and its hidden truth: biases (N, 3) and the heading offset of its north."""

    table: ImuTable
    gyro_bias_radps: np.ndarray
    accel_bias_mps2: np.ndarray
    yaw_offset_rad: float


def simulate_imu(
    traj: Trajectory, t_ns: np.ndarray, start_ns: int, rng: np.random.Generator, cfg: SimConfig
) -> ImuSim:
    """IMU samples at stamps ``t_ns`` (N,)."""
    t = rel_seconds(t_ns, start_ns)
    k = traj.sample(t)
    n = t.size
    zeros = np.zeros(n)
    f_body = np.stack([k.a_fwd_mps2, k.lateral_accel_mps2, np.full(n, cfg.gravity_mps2)], axis=1)
    omega_body = np.stack([zeros, zeros, k.yaw_rate_radps], axis=1)
    mounted = any(cfg.imu_rotation_rpy_deg) or any(cfg.imu_lever_arm_m)
    if mounted:
        f_body, omega_body, r_body_imu = mount_imu(f_body, omega_body, t, cfg)

    gb = random_walk(rng, t, start=rng.normal(0.0, cfg.gyro_bias_init, 3), density=cfg.gyro_bias_walk)
    ab = random_walk(rng, t, start=rng.normal(0.0, cfg.accel_bias_init, 3), density=cfg.accel_bias_walk)
    root_rate = np.sqrt(cfg.imu_rate_hz)
    gyro = omega_body + gb + rng.normal(0.0, cfg.gyro_noise_density * root_rate, (n, 3))
    accel = f_body + ab + rng.normal(0.0, cfg.accel_noise_density * root_rate, (n, 3))

    yaw_offset = float(rng.uniform(-np.pi, np.pi))
    tilt = np.radians(cfg.orient_tilt_sigma_deg)
    roll_e = ou_process(rng, t, tau_s=5.0, sigma=tilt)
    pitch_e = ou_process(rng, t, tau_s=5.0, sigma=tilt)
    yaw_e = ou_process(rng, t, tau_s=60.0, sigma=np.radians(cfg.orient_yaw_sigma_deg))
    orient = quat_wxyz_from_euler(roll_e, pitch_e, k.yaw_rad + yaw_offset + yaw_e)
    if mounted:  # the IMU's own orientation: the body's, then its mounting
        from scipy.spatial.transform import Rotation

        q = Rotation.from_quat(orient[:, [1, 2, 3, 0]]) * Rotation.from_matrix(r_body_imu)
        orient = q.as_quat()[:, [3, 0, 1, 2]]
    return ImuSim(ImuTable(t_ns, accel, gyro, orient), gb, ab, yaw_offset)


def mount_imu(
    f_body: np.ndarray, omega_body: np.ndarray, t_s: np.ndarray, cfg: SimConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What an IMU mounted as ``cfg`` says (`imu_rotation_rpy_deg`, `imu_lever_arm_m`) feels, from the body
    origin's specific force ``f_body`` and rate ``omega_body`` (N, 3) at times ``t_s`` (N,): the specific force of
    its point, f + alpha x r + omega x (omega x r), and both in its own axes; and R (3, 3), its axes in base_link
    (v_body = R v_imu)."""
    from scipy.spatial.transform import Rotation

    r = np.asarray(cfg.imu_lever_arm_m, dtype=np.float64)
    rot = Rotation.from_euler("xyz", cfg.imu_rotation_rpy_deg, degrees=True).as_matrix()
    alpha = np.gradient(omega_body, t_s, axis=0) if t_s.size > 1 else np.zeros_like(omega_body)
    f_point = f_body + np.cross(alpha, r) + np.cross(omega_body, np.cross(omega_body, r))
    return f_point @ rot, omega_body @ rot, rot


@dataclass(frozen=True, eq=False)
class WheelSim:
    """The wheel table and its hidden truth: the radius error and the slip episodes (E, 2) s."""

    table: WheelTable
    scale_error: float
    slip_spans_s: np.ndarray
    slip_ratio: np.ndarray


def simulate_wheel(
    traj: Trajectory, t_ns: np.ndarray, start_ns: int, rng: np.random.Generator, cfg: SimConfig
) -> WheelSim:
    """Encoder distance at stamps ``t_ns`` (N,): reported = counts x 2 pi r_nominal / PPR, where the
    true radius is r_nominal (1 + scale_error), so the reading is rolled / (1 + scale_error)."""
    t = rel_seconds(t_ns, start_ns)
    magnitude = rng.uniform(cfg.wheel_scale_error_min, cfg.wheel_scale_error_max)
    scale_error = float(magnitude if rng.random() < 0.5 else -magnitude)
    spans = episodes(rng, cfg.duration_s, per_min=cfg.wheel_slips_per_min, length_s=(0.5, 3.0))
    ratio = rng.uniform(0.1, 0.4, len(spans))

    tf = traj.t_fine_s
    slip = np.zeros_like(tf)
    for (a, b), r in zip(spans, ratio, strict=True):
        ramp = min(0.2, 0.5 * (b - a))
        rise = np.clip((tf - a) / ramp, 0.0, 1.0)
        fall = np.clip((b - tf) / ramp, 0.0, 1.0)
        slip = np.maximum(slip, r * np.minimum(rise, fall))
    rate = traj.v_fine * (1.0 - slip)
    rolled = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * DT_FINE_S)])
    reading = np.interp(t, tf, rolled) / (1.0 + scale_error)

    tick_m = 2.0 * np.pi * cfg.wheel_radius_m / cfg.wheel_ppr
    phase = rng.uniform(0.0, 1.0)
    counts = np.floor(reading / tick_m + phase) - np.floor(phase)
    return WheelSim(WheelTable(t_ns, counts * tick_m), scale_error, spans, ratio)


@dataclass(frozen=True, eq=False)
class TotalStationSim:
    """The total-station table and the dropout episodes (E, 2) s."""

    table: TotalStationTable
    dropout_spans_s: np.ndarray
    prism_lever_body_m: np.ndarray


def simulate_total_station(
    traj: Trajectory, t_ns: np.ndarray, start_ns: int, rng: np.random.Generator, cfg: SimConfig
) -> TotalStationSim:
    """Prism positions at the stamps ``t_ns`` (N,) that survive the dropouts."""
    spans = episodes(rng, cfg.duration_s, per_min=cfg.ts_dropouts_per_min, length_s=(1.0, 6.0))
    t = rel_seconds(t_ns, start_ns)
    keep = ~in_episodes(t, spans) & (rng.random(t.size) >= cfg.ts_drop_prob)
    k = traj.sample(t[keep])
    lever = np.array([0.0, 0.0, cfg.prism_height_m])
    # The floor is flat (no roll or pitch), so the body-z lever arm is vertical in the world.
    pos = k.p_world_m + lever + rng.normal(0.0, cfg.ts_sigma_m, (int(keep.sum()), 3))
    return TotalStationSim(TotalStationTable(t_ns[keep], pos), spans, lever)
