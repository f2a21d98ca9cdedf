"""A slip's onset taken back out of the graph: the wheel factors that averaged readings the detector flagged late.

The slip detector (`slips`) judges each reading against the IMU over the span before it, so the readings of a
slip's first few tenths of a second are in wheel factors by the time it flags the slip, and they read the wheel's
shortfall as the cart's speed. Left there, they pull the estimate for as long as their keyframes stay in the
window, and the batch solve of the whole run for good. When the detector flags a slip whose span began at t0
(`SlipDetector.onset_ns`), every recent wheel factor that averaged a reading at or after t0 is replaced, in the next
update, by the factor of its readings before t0 (the non-holonomic rows alone when none is left): the smoother
removes the old factor by its slot in iSAM2's factor list, the run's recorded graph drops it too, so the batch
solve sees the factors the smoother ended with.

Only keyframes within `keep_s` of the newest are kept here: the detector's span is a fraction of a second, the
smoother's window seconds, so a factor to replace is always still in the window (checked all the same).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import gtsam

from gpr_fusion.config import FusionConfig
from gpr_fusion.keyframes import Keyframe, interval_wheel_factor

#: A wheel reading as the keyframe builder keeps it: (t_ns, forward speed m/s, variance (m/s)^2).
Reading = tuple[int, float, float]


@dataclass(frozen=True)
class WheelFactor:
    """The wheel factor of the keyframe interval (`prev`, keyframe `k` at `t_ns`] as it is in the smoother: the
    readings it averaged, the wheel scale it applied, its slot in the smoother's factor list and its position in the
    run's recorded graph (unused when the run is not recorded)."""

    prev: Keyframe
    k: int
    t_ns: int
    used: tuple[Reading, ...]
    scale: float
    slot: int
    recorded_at: int


@dataclass(frozen=True)
class Retraction:
    """`old` to remove, `factor` (its interval's factor from the readings `used`, those before the slip) to add."""

    old: WheelFactor
    factor: gtsam.NonlinearFactor
    used: tuple[Reading, ...]

    @property
    def taken_back(self) -> int:
        """How many of `old`'s readings the replacement leaves out."""
        return len(self.old.used) - len(self.used)

    def placed(self, slot: int, recorded_at: int) -> WheelFactor:
        """The replacement as it is in the smoother once added."""
        return replace(self.old, used=self.used, slot=slot, recorded_at=recorded_at)


class RecentWheelFactors:
    """The wheel factors of the keyframes within `keep_s` of the newest one, in the order they went in."""

    def __init__(self, keep_s: float) -> None:
        self.keep_ns = int(round(keep_s * 1e9))
        self._factors: deque[WheelFactor] = deque()

    def __len__(self) -> int:
        return len(self._factors)

    def add(self, factor: WheelFactor) -> None:
        self._factors.append(factor)
        while self._factors[0].t_ns < factor.t_ns - self.keep_ns:
            self._factors.popleft()

    def retract(self, since_ns: int, config: FusionConfig) -> list[Retraction]:
        """Take the factors that averaged a reading at or after `since_ns` out of this list, each with its
        replacement from its earlier readings."""
        out, keep = [], deque()
        for f in self._factors:
            if not any(t >= since_ns for t, _, _ in f.used):
                keep.append(f)
                continue
            used = tuple(w for w in f.used if w[0] < since_ns)
            out.append(Retraction(f, interval_wheel_factor(config, used, f.prev, f.k, f.t_ns, f.scale), used))
        self._factors = keep
        return out
