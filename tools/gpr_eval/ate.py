"""Absolute trajectory error against the total station, and its length-weighted mean (paper eq. 7, 8).

ATE of one trajectory (paper eq. 8): the estimate is matched to the ground-truth stamps (linear
interpolation between the two poses around each stamp, never across a hole longer than
``max_gap_s``), rigidly aligned to the ground truth (SE(3), no scale: Umeyama, via evo), and

    ATE = sqrt(mean_j |p_est,j - p_gt,j|^2)

over the matched stamps. The ground truth is the total-station prism track (``ts_meas.csv``),
which real CMU-GPR folders hold too; its constant lever arm to the body origin is vertical on
the generator's flat floor and disappears in the alignment.

Weighted-ATE over M trajectories (paper eq. 7): ``sum_i L_i ATE_i / sum_i L_i`` with L_i the
length of trajectory i, here the arc length of the smoothed total-station track
(`track_length_m`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from evo.core import metrics
from evo.core.trajectory import PosePath3D

from gpr_eval.errors import TrajectoryError
from gpr_training.odom.config import LabelConfig
from gpr_training.odom.dataset import track_distance_m


@dataclass(frozen=True, eq=False)
class AteResult:
    """ATE of one trajectory and the matched, aligned points it came from.

    Shapes: ``t_ns`` (K,) matched ground-truth stamps, ``error_m`` (K,), ``est_aligned_m`` and
    ``gt_m`` (K, 3); ``R_gt_est`` (3, 3) and ``t_gt_est_m`` (3,) map the estimate's frame into
    the ground truth's. With fewer than the required matches ``ate_m`` is NaN and K may be 0.
    """

    ate_m: float
    t_ns: np.ndarray
    error_m: np.ndarray
    est_aligned_m: np.ndarray
    gt_m: np.ndarray
    R_gt_est: np.ndarray
    t_gt_est_m: np.ndarray

    @property
    def n_matched(self) -> int:
        return int(self.t_ns.size)

    def align(self, p_m: np.ndarray) -> np.ndarray:
        """Points ``(N, 3)`` of the estimate's frame in the ground truth's frame."""
        return np.asarray(p_m, dtype=np.float64) @ self.R_gt_est.T + self.t_gt_est_m


def _track(name: str, t_ns: np.ndarray, p_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t_ns)
    p = np.asarray(p_m, dtype=np.float64)
    if t.ndim != 1 or t.dtype.kind not in "iu":
        raise TrajectoryError(f"{name}: stamps must be a 1-D integer array of ns, got {t.dtype} {t.shape}")
    if p.shape != (t.size, 3):
        raise TrajectoryError(f"{name}: positions must have shape ({t.size}, 3), got {p.shape}")
    if t.size > 1 and not (np.diff(t) > 0).all():
        i = int(np.argmax(np.diff(t) <= 0))
        raise TrajectoryError(f"{name}: stamps must increase; stamp {i + 1} ({t[i + 1]}) follows {t[i]}")
    if not np.isfinite(p).all():
        raise TrajectoryError(f"{name}: positions hold non-finite values")
    return t.astype(np.int64), p


def match_to_ground_truth(
    est_t_ns: np.ndarray, est_p_m: np.ndarray, gt_t_ns: np.ndarray, gt_p_m: np.ndarray, *, max_gap_s: float = 0.5
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The estimate at the ground-truth stamps it covers: ``(t (K,), est (K, 3), gt (K, 3))``.

    A ground-truth stamp is used when the estimate has a pose at it, or two poses less than
    ``max_gap_s`` apart around it (linear interpolation between them).
    """
    te, pe = _track("estimate", est_t_ns, est_p_m)
    tg, pg = _track("ground truth", gt_t_ns, gt_p_m)
    if te.size == 0 or tg.size == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3))
    j = np.searchsorted(te, tg, side="left")  # te[j - 1] < tg <= te[j]
    exact = (j < te.size) & (te[np.minimum(j, te.size - 1)] == tg)
    inside = (j > 0) & (j < te.size)
    lo, hi = np.maximum(j - 1, 0), np.minimum(j, te.size - 1)
    short = (te[hi] - te[lo]) <= int(max_gap_s * 1e9)
    use = exact | (inside & short)
    lo, hi, tq = lo[use], hi[use], tg[use]
    span = (te[hi] - te[lo]).astype(np.float64)
    w = np.where(span > 0, (tq - te[lo]) / np.where(span > 0, span, 1.0), 1.0)
    est = pe[lo] + w[:, None] * (pe[hi] - pe[lo])
    est[exact[use]] = pe[hi[exact[use]]]
    return tq, est, pg[use]


def position_ate(
    est_t_ns: np.ndarray,
    est_p_m: np.ndarray,
    gt_t_ns: np.ndarray,
    gt_p_m: np.ndarray,
    *,
    max_gap_s: float = 0.5,
    min_matched: int = 10,
) -> AteResult:
    """ATE [m] of a trajectory ``(N,)``, ``(N, 3)`` against ground truth ``(G,)``, ``(G, 3)`` (module doc)."""
    t, est, gt = match_to_ground_truth(est_t_ns, est_p_m, gt_t_ns, gt_p_m, max_gap_s=max_gap_s)
    if t.size < max(min_matched, 3):
        return AteResult(float("nan"), t, np.full(t.size, np.nan), est, gt, np.eye(3), np.zeros(3))
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    ref = PosePath3D(positions_xyz=gt, orientations_quat_wxyz=identity)
    path = PosePath3D(positions_xyz=est.copy(), orientations_quat_wxyz=identity.copy())
    R, trans, _ = path.align(ref, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, path))
    return AteResult(
        ate_m=float(ape.get_statistic(metrics.StatisticsType.rmse)),
        t_ns=t,
        error_m=np.asarray(ape.error, dtype=np.float64),
        est_aligned_m=np.asarray(path.positions_xyz, dtype=np.float64),
        gt_m=gt,
        R_gt_est=np.asarray(R, dtype=np.float64),
        t_gt_est_m=np.asarray(trans, dtype=np.float64),
    )


def weighted_ate(ates_m: Sequence[float], lengths_m: Sequence[float]) -> float:
    """Paper eq. 7: the mean of the ATEs weighted by the trajectory lengths.

    NaN when any ATE is NaN (a failed trajectory is not silently left out) or there is none.
    """
    a = np.asarray(ates_m, dtype=np.float64)
    w = np.asarray(lengths_m, dtype=np.float64)
    if a.shape != w.shape or a.ndim != 1:
        raise TrajectoryError(f"weighted_ate: {a.shape} ATEs for {w.shape} lengths")
    if a.size == 0 or not np.isfinite(a).all():
        return float("nan")
    if not (np.isfinite(w).all() and (w > 0).all()):
        raise TrajectoryError(f"weighted_ate: lengths must be positive, got {w.tolist()}")
    return float(np.sum(w * a) / np.sum(w))


def track_length_m(gt_t_ns: np.ndarray, gt_p_m: np.ndarray, *, smooth_s: float = 0.2, max_gap_s: float = 1.0) -> float:
    """Length [m] of a ground-truth track ``(G,)``, ``(G, 3)``.

    Where samples are at most ``max_gap_s`` apart: the arc length of the Gaussian local-linear
    smoothed track (`gpr_training.odom.dataset.track_distance_m`, sigma ``smooth_s``: the mm-level
    noise of a standing prism adds nothing); across a longer gap (line of sight lost): the
    straight line between the samples on either side.
    """
    t, p = _track("ground truth", gt_t_ns, gt_p_m)
    if t.size < 2:
        return 0.0
    if max_gap_s >= 8.0 * smooth_s:
        raise TrajectoryError(f"track_length_m: max_gap_s {max_gap_s} must be below 8 x smooth_s ({8 * smooth_s})")
    cfg = LabelConfig(smooth_s=smooth_s, arc_step_s=0.05)
    cuts = np.flatnonzero(np.diff(t) > int(max_gap_s * 1e9)) + 1
    edges = [0, *cuts.tolist(), t.size]
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b - a >= 2:
            total += float(track_distance_m(t[a:b], p[a:b], t[a : a + 1], t[b - 1 : b], cfg)[0])
    for c in cuts.tolist():
        total += float(np.linalg.norm(p[c] - p[c - 1]))
    return total
