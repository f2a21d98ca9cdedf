"""The published pose: continuous, as REP-105 asks of the odom frame, and converging to the estimate.

The smoother's newest pose can jump. A standstill that re-measures the gyro bias, say, turns
the heading of the whole window, and the newest pose, tens of metres from where the heading
was last pinned, moves sideways by decimetres between two updates: the estimate is right to
move, a cart cannot. `ContinuousPose` publishes instead the last published pose moved by the
estimated motion since the previous update (the smoother's *current* estimates of both
keyframes, so a revision of the past moves neither), plus at most a bounded share of what
separates it from the estimate: `max_rate_mps` x dt in position and `max_rate_radps` x dt in
rotation. It never jumps by more than that, and it reaches the estimate once the estimate
stops moving. Both rates at 0 publish the estimate as is. After a graph reset (whose first
keyframe has no previous one) it starts again from the estimate.
"""

from __future__ import annotations

import gtsam
import numpy as np


class ContinuousPose:
    """The published pose of each update (`follow`), and its offset from the estimate (`published_of`)."""

    def __init__(self, max_rate_mps: float, max_rate_radps: float) -> None:
        self.max_rate_mps = float(max_rate_mps)
        self.max_rate_radps = float(max_rate_radps)
        self._published: gtsam.Pose3 | None = None
        self._estimate: gtsam.Pose3 | None = None
        self._t_ns: int | None = None

    @property
    def enabled(self) -> bool:
        return self.max_rate_mps > 0.0 or self.max_rate_radps > 0.0

    def reset(self) -> None:
        """Forget the published pose: the next `follow` publishes its estimate as is."""
        self._published = self._estimate = self._t_ns = None

    def follow(self, t_ns: int, estimate: gtsam.Pose3, previous_now: gtsam.Pose3 | None) -> gtsam.Pose3:
        """The pose to publish at `t_ns` for the newest `estimate`; `previous_now` is the current
        estimate of the previously published keyframe (None when it is gone: start, reset)."""
        if not self.enabled or self._published is None or previous_now is None or self._t_ns is None:
            self._published, self._estimate, self._t_ns = estimate, estimate, t_ns
            return estimate
        dt_s = max((t_ns - self._t_ns) * 1e-9, 0.0)
        predicted = self._published.compose(previous_now.between(estimate))
        R_pred, R_est = predicted.rotation(), estimate.rotation()
        rot = gtsam.Rot3.Logmap(R_pred.between(R_est))
        trans = estimate.translation() - predicted.translation()
        rot = _clipped(rot, self.max_rate_radps * dt_s) if self.max_rate_radps > 0.0 else rot
        trans = _clipped(trans, self.max_rate_mps * dt_s) if self.max_rate_mps > 0.0 else trans
        self._published = gtsam.Pose3(R_pred.compose(gtsam.Rot3.Expmap(rot)), predicted.translation() + trans)
        self._estimate, self._t_ns = estimate, t_ns
        return self._published

    def published_of(self, pose: gtsam.Pose3) -> gtsam.Pose3:
        """`pose`, a prediction from the last followed estimate, moved onto the published path."""
        if self._published is None or self._estimate is None:
            return pose
        return self._published.compose(self._estimate.between(pose))


def _clipped(x: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.linalg.norm(x))
    return x if norm <= limit else x * (limit / norm)
