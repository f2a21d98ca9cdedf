"""The keyframe trigger: N IMU samples since the last keyframe, or a timer interval elapsed.

Pure bookkeeping, no clock of its own: the estimator reports IMU samples and passes the time
of the node's ROS clock (which follows /clock in replay) to `due_on_timer`.
"""

from __future__ import annotations

IMU_COUNT = "imu_count"
TIMER = "timer"


class KeyframeTrigger:
    """Decides when the next keyframe is due.

    `restart(t_ns)` marks a keyframe at `t_ns`; after `imu_samples` calls of `count_imu()`
    `due_on_count()` is true; `due_on_timer(now_ns)` is true once `now_ns - t_ns >= interval_ns`.
    """

    def __init__(self, *, imu_samples: int, interval_ns: int) -> None:
        if imu_samples < 1:
            raise ValueError(f"imu_samples must be >= 1, got {imu_samples}")
        if interval_ns <= 0:
            raise ValueError(f"interval_ns must be > 0, got {interval_ns}")
        self.imu_samples = int(imu_samples)
        self.interval_ns = int(interval_ns)
        self._last_keyframe_ns: int | None = None
        self._count = 0

    @property
    def last_keyframe_ns(self) -> int | None:
        """Stamp of the last keyframe, None before the first."""
        return self._last_keyframe_ns

    @property
    def samples_since_keyframe(self) -> int:
        """IMU samples counted since the last keyframe."""
        return self._count

    @property
    def samples_to_keyframe(self) -> int | None:
        """IMU samples still to come until the count makes a keyframe (1: the next one); None before the first."""
        if self._last_keyframe_ns is None:
            return None
        return max(self.imu_samples - self._count, 0)

    @property
    def deadline_ns(self) -> int | None:
        """Clock time at which the timer fires, None before the first keyframe."""
        if self._last_keyframe_ns is None:
            return None
        return self._last_keyframe_ns + self.interval_ns

    def restart(self, t_ns: int) -> None:
        """A keyframe was made at `t_ns`: restart the count and the timer."""
        self._last_keyframe_ns = int(t_ns)
        self._count = 0

    def clear(self) -> None:
        """Forget the last keyframe (graph reset): nothing is due until the next `restart`."""
        self._last_keyframe_ns = None
        self._count = 0

    def count_imu(self) -> None:
        """One IMU sample arrived for the current interval."""
        self._count += 1

    def due_on_count(self) -> bool:
        """True when N IMU samples have accumulated since the last keyframe."""
        return self._last_keyframe_ns is not None and self._count >= self.imu_samples

    def due_on_timer(self, now_ns: int) -> bool:
        """True when the timer interval has elapsed at clock time `now_ns`."""
        deadline = self.deadline_ns
        return deadline is not None and now_ns >= deadline

    def reason(self, now_ns: int | None = None) -> str | None:
        """`IMU_COUNT`, `TIMER` or None: which trigger (count first) is due now."""
        if self.due_on_count():
            return IMU_COUNT
        if now_ns is not None and self.due_on_timer(now_ns):
            return TIMER
        return None
