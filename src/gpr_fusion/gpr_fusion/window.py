"""The smoother window: gtsam's fixed-lag smoother over the recent keyframes of one graph segment, and the run's
history of the keyframes that left it.

Keyframe k's keys are X(k) Pose3 (body in odom), V(k) velocity in odom, B(k) IMU bias. Stamps handed to the
smoother are seconds since the segment's first keyframe, floored to blocks of `marginalize_block_s`, so keyframes
leave the window a block at a time (docs/DESIGN.md, sections 2.7 and 4.8).
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from gpr_fusion.config import FusionConfig
from gpr_fusion.frames import quat_xyzw
from gpr_fusion.state import TrajectoryHistory


def isam2_params(c: FusionConfig) -> gtsam.ISAM2Params:
    """iSAM2's parameters from the config: factorization, relinearization thresholds, wildfire threshold."""
    params = gtsam.ISAM2Params()
    params.setFactorization(c.factorization)
    thresholds = gtsam.ISAM2ThresholdMap()
    pose_thresholds = [c.relinearize_rotation_rad] * 3 + [c.relinearize_translation_m] * 3
    thresholds.insert(("x", np.array(pose_thresholds)))
    thresholds.insert(("v", np.full(3, c.relinearize_velocity_mps)))
    thresholds.insert(("b", np.full(6, c.relinearize_bias)))
    params.setRelinearizeThreshold(thresholds)
    params.relinearizeSkip = c.relinearize_skip
    params.enableRelinearization = c.relinearize
    # reuse the factor slots that marginalisation empties: the factor list stays the window's size
    params.findUnusedFactorSlots = True
    params.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(c.wildfire_threshold))
    return params


@dataclass(frozen=True)
class Solution:
    """The smoother's estimate of the newest keyframe after an update.

    `covs`: the marginal blocks (pose (6, 6), pose-velocity (6, 3), velocity (3, 3), bias (6, 6)), or None when
    covariances are off; `carried`: they are the previous keyframe's (see `SmootherWindow.update`).
    """

    pose: gtsam.Pose3
    velocity: np.ndarray
    bias: gtsam.imuBias.ConstantBias
    covs: tuple[np.ndarray, ...] | None
    carried: bool


class HistoryBuffer:
    """Keyframe rows in flat typed arrays: no Python object per row for the collector to walk."""

    def __init__(self) -> None:
        self.t_ns, self.p, self.q, self.v = array("q"), array("d"), array("d"), array("d")

    def append(self, t_ns: int, p: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
        self.t_ns.append(t_ns)
        self.p.extend(p.tolist())
        self.q.extend(q.tolist())
        self.v.extend(v.tolist())

    def joined(self, other: HistoryBuffer) -> TrajectoryHistory:
        """These rows followed by `other`'s, as arrays (copies)."""

        def cat(a: array, b: array, dtype: type, width: int) -> np.ndarray:
            return np.concatenate([np.frombuffer(a, dtype), np.frombuffer(b, dtype)]).reshape(-1, width)

        return TrajectoryHistory(
            t_ns=cat(self.t_ns, other.t_ns, np.int64, 1).ravel(),
            p_odom_m=cat(self.p, other.p, np.float64, 3),
            quat_xyzw=cat(self.q, other.q, np.float64, 4),
            v_odom_mps=cat(self.v, other.v, np.float64, 3),
        )


class RunHistory:
    """What the run keeps since its start (or last restart): the keyframes that left the window, as they left it,
    and with `record`, every factor, initial value and keyframe (index, t_ns) handed to the smoother, and the left
    keyframes' estimates (`frozen`), for a batch solve of the whole run (`gpr_fusion.batch`)."""

    def __init__(self, record: bool) -> None:
        self.record = record
        self.restart()

    def restart(self) -> None:
        self.rows = HistoryBuffer()
        self.factors = gtsam.NonlinearFactorGraph()
        self.values = gtsam.Values()
        self.keyframes: list[tuple[int, int]] = []
        self.frozen = gtsam.Values()

    def freeze(self, row: tuple[int, np.ndarray, np.ndarray, np.ndarray], values: gtsam.Values | None) -> None:
        """Keep a keyframe that leaves the window: its row (t_ns, position, quat_xyzw, velocity) and, when
        recording, its estimate."""
        self.rows.append(*row)
        if values is not None:
            self.frozen.insert(values)

    def add(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, k: int, t_ns: int) -> None:
        if self.record:
            for n in range(graph.size()):
                self.factors.add(graph.at(n))
            self.values.insert(values)
            self.keyframes.append((k, t_ns))

    def remove(self, position: int) -> None:
        """Drop the recorded factor at `position` (its slot stays empty; gtsam skips it)."""
        if self.record:
            self.factors.remove(position)


class SmootherWindow:
    """The fixed-lag smoother of one graph segment and the (t_ns, index, smoother stamp) of its keyframes, oldest
    first. A failure reset discards it; the next segment starts a new one."""

    def __init__(self, config: FusionConfig, params: gtsam.ISAM2Params, t0_ns: int, k0: int) -> None:
        self.config = config
        self.smoother = gtsam.IncrementalFixedLagSmoother(config.smoother_lag_s, params)
        self.t0_ns = t0_ns
        self.rows: list[tuple[int, int, float]] = [(t0_ns, k0, 0.0)]

    def stamp(self, t_ns: int) -> float:
        """The smoother stamp of `t_ns`: block-floored seconds since the segment start."""
        block_ns = int(round(self.config.marginalize_block_s * 1e9))
        return ((t_ns - self.t0_ns) // block_ns) * self.config.marginalize_block_s

    def marginalise_before(self, cutoff_s: float, history: RunHistory) -> None:
        """The smoother drops keys stamped < newest - lag in the next update: their estimates go to the history
        first."""
        while self.rows and self.rows[0][2] < cutoff_s:
            t_ns, index, _ = self.rows.pop(0)
            history.freeze(self.read(index, t_ns), self.state_values(index) if history.record else None)

    def update(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, k: int, t_s: float,
        carried_covs: tuple[np.ndarray, ...] | None, remove: list[int] | None = None,
    ) -> Solution:
        """Add keyframe k's factors and values, remove the factors in the slots `remove`, and solve; raises what
        gtsam raises.

        With `carried_covs` (after a late GPR factor: the newest state sits deep in the Bayes tree and its marginal
        costs a long walk) those stand in for the marginals until the next update.
        """
        s = self.smoother
        s.update(graph, values, {X(k): t_s, V(k): t_s, B(k): t_s}, remove or [])
        pose = s.calculateEstimatePose3(X(k))
        velocity = np.asarray(s.calculateEstimateVector(V(k)))
        bias = s.calculateEstimateConstantBias(B(k))
        covs = carried_covs
        if covs is None and self.config.compute_covariance:
            # One joint marginal from the smoother's iSAM2 (a reference, not a copy): one Bayes-tree walk
            # instead of three, and the rotation-velocity cross term.
            joint = s.getISAM2().jointMarginalCovariance([X(k), V(k), B(k)])
            blocks = ((X(k), X(k)), (X(k), V(k)), (V(k), V(k)), (B(k), B(k)))
            covs = tuple(joint.at(a, b) for a, b in blocks)
        return Solution(pose, velocity, bias, covs, carried=carried_covs is not None)

    def new_slots(self) -> list[int]:
        """The slots in iSAM2's factor list of the last update's factors, in the order of its graph."""
        return list(self.smoother.getISAM2Result().getNewFactorsIndices())

    def holds(self, index: int) -> bool:
        """Whether keyframe `index` is still in the window."""
        return bool(self.rows) and self.rows[0][1] <= index

    def pose(self, index: int) -> gtsam.Pose3:
        return self.smoother.calculateEstimatePose3(X(index))

    def state_values(self, index: int) -> gtsam.Values:
        """The smoother's current estimate of keyframe `index`'s pose, velocity and bias."""
        s, values = self.smoother, gtsam.Values()
        values.insert(X(index), s.calculateEstimatePose3(X(index)))
        values.insert(V(index), s.calculateEstimateVector(V(index)))
        values.insert(B(index), s.calculateEstimateConstantBias(B(index)))
        return values

    def read(self, index: int, t_ns: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """(t_ns, position (3,), quat_xyzw (4,), odom velocity (3,)) of keyframe `index`."""
        pose = self.pose(index)
        velocity = np.asarray(self.smoother.calculateEstimateVector(V(index)))
        return t_ns, pose.translation(), quat_xyzw(pose.rotation()), velocity
