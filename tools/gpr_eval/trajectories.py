"""Trajectories as files other tools read, and the check for motion a cart cannot make.

Lateral step: between two consecutive matched ground-truth stamps (at most ``max_gap_s``
apart), the horizontal step of the aligned estimate across the true direction of travel,
|d_est × d_gt / |d_gt||. A cart on wheels does not move sideways, so a step of 10 cm across
its track in 0.2 s is an estimator artefact (a jump where a correction landed), not motion.
Where the truth stands still (|d_gt| < 1 mm) the whole horizontal step counts.

TUM files (`write_tum`): one pose per line, ``stamp_s x y z qx qy qz qw``, the format `evo`
and most trajectory tools read. The estimate is written in the ground truth's frame after
Table II's SE(3) alignment; the ground truth (the total station's prism, no orientation) with
the identity quaternion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from gpr_eval.ate import AteResult

LATERAL_STEP_LIMIT_M = 0.10
_STANDING_STEP_M = 1e-3


def lateral_steps(ate: AteResult, *, max_gap_s: float = 0.5) -> np.ndarray:
    """Lateral steps (S,) [m] of the aligned estimate between consecutive matched stamps (module doc)."""
    if ate.n_matched < 2:
        return np.zeros(0)
    close = np.diff(ate.t_ns) <= int(max_gap_s * 1e9)
    d_est = np.diff(ate.est_aligned_m[:, :2], axis=0)[close]
    d_gt = np.diff(ate.gt_m[:, :2], axis=0)[close]
    length = np.linalg.norm(d_gt, axis=1)
    moving = length >= _STANDING_STEP_M
    across = np.abs(d_est[:, 0] * d_gt[:, 1] - d_est[:, 1] * d_gt[:, 0]) / np.where(moving, length, 1.0)
    return np.where(moving, across, np.linalg.norm(d_est, axis=1))


def step_summary(ate: AteResult, *, max_gap_s: float = 0.5) -> dict[str, float | int | None]:
    """``max_lateral_step_m`` (None without steps) and ``steps_over_10cm`` of one trajectory."""
    steps = lateral_steps(ate, max_gap_s=max_gap_s)
    return {
        "max_lateral_step_m": round(float(steps.max()), 4) if steps.size else None,
        "steps_over_10cm": int(np.sum(steps > LATERAL_STEP_LIMIT_M)),
    }


def write_tum(path: Path, t_ns: np.ndarray, p_m: np.ndarray, quat_xyzw: np.ndarray | None = None) -> Path:
    """Write poses ``t_ns`` (N,), ``p_m`` (N, 3), ``quat_xyzw`` (N, 4) (None: identity) as a TUM file."""
    t = np.asarray(t_ns, dtype=np.int64)
    p = np.asarray(p_m, dtype=np.float64).reshape(t.size, 3)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1)) if quat_xyzw is None else np.asarray(quat_xyzw).reshape(t.size, 4)
    path.parent.mkdir(parents=True, exist_ok=True)
    seconds, nanos = np.divmod(t, 1_000_000_000)
    with path.open("w") as f:
        for s, ns, row_p, row_q in zip(seconds.tolist(), nanos.tolist(), p.tolist(), q.tolist(), strict=True):
            f.write(f"{s}.{ns:09d} " + " ".join(f"{x:.6f}" for x in row_p) + " "
                    + " ".join(f"{x:.9f}" for x in row_q) + "\n")
    return path


def aligned(ate: AteResult, p_m: np.ndarray, quat_xyzw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 3) and orientations (N, 4) of the estimate's frame in the ground truth's frame."""
    R = Rotation.from_matrix(ate.R_gt_est)
    return ate.align(p_m), (R * Rotation.from_quat(np.asarray(quat_xyzw).reshape(-1, 4))).as_quat()


def write_sequence(out_dir: Path, result) -> list[Path]:  # noqa: ANN001 - gpr_eval.pipeline.SequenceResult
    """``trajectories/<sequence>/``: ground_truth.tum and ``<mode>_final.tum`` / ``<mode>_published.tum``."""
    folder = out_dir / "trajectories" / result.name
    written = [write_tum(folder / "ground_truth.tum", result.gt_t_ns, result.gt_p_m)]
    for mode, m in result.modes.items():
        runs = (("final", m.ate, m.run.final.t_ns, m.run.final.p_odom_m, m.run.final.quat_xyzw),
                ("published", m.ate_causal, m.run.causal_t_ns, m.run.causal_p_m, m.run.causal_quat_xyzw))
        for kind, ate, t_ns, p_m, q in runs:
            if not np.isfinite(ate.ate_m) or len(t_ns) == 0:
                continue
            p_gt, q_gt = aligned(ate, p_m, q)
            written.append(write_tum(folder / f"{mode}_{kind}.tum", t_ns, p_gt, q_gt))
    return written
