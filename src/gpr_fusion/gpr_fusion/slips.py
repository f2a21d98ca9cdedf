"""Wheel slips found against the IMU: the wheel's readings while it slips are left out of the graph.

A slipping wheel turns slower than the cart moves, so its speed reading drops by tens of per cent within a
fraction of a second while the accelerometer feels no such deceleration. In the graph the wheel factors count as
independent measurements at the keyframe rate, so over a slip of a second their sum outweighs the IMU's integrated
acceleration and the estimate follows the slipping wheel; a robust kernel on each factor does not change that.
This detector compares the two directly, before the graph:

- the IMU's change of forward speed over the last `window_s`: the integral of the body-frame forward specific
  force less its mean over the trailing `bias_window_s` (which holds the accelerometer's bias and the component of
  gravity along a tilted forward axis, both slow);
- the wheel's change of speed over the same span, each end the mean of its readings over `average_s` (one
  reading's noise would start false slips).

When the wheel's speed falls short of the IMU's by more than `threshold_mps` (in the direction of travel) a slip
begins: the speed it should read is the wheel's at the start of that span plus the IMU's change since then, and
every reading is held back until the wheel's mean is back within ``threshold_mps / 2`` of it, or `max_s` after
the span's start (the IMU's integrated speed drifts; beyond that the wheel is trusted again). Bounded cost: O(1)
per sample and the IMU samples of `bias_window_s`. Where the IMU does not cover the span (at start-up, or a gap in
it longer than `average_s`, across which nothing is integrated) nothing is judged and a slip ends: the wheel is then
all the graph has. The readings from the span's start (`onset_ns`) to the first flag are already in the graph when
it flags; the estimator takes them back out (`retraction`).

Readings arrive in stamp order with the IMU's (the estimator's order). Stamps are int ns.
"""

from __future__ import annotations

import bisect
from collections import deque
from statistics import fmean


class SlipDetector:
    """Flags the wheel readings of a slip (`slipping`) from the forward specific force (`add_imu`)."""

    def __init__(
        self, *, threshold_mps: float, window_s: float, average_s: float, max_s: float, bias_window_s: float
    ) -> None:
        self.threshold_mps = float(threshold_mps)
        self.window_ns = int(round(window_s * 1e9))
        self.average_ns = int(round(average_s * 1e9))
        self.max_ns = int(round(max_s * 1e9))
        self.bias_window_ns = int(round(bias_window_s * 1e9))
        self.reset()

    def reset(self) -> None:
        """Forget everything (a restart of the estimator)."""
        self._force: deque[tuple[int, float]] = deque()  # (t_ns, forward specific force) of the bias window
        self._force_sum = 0.0
        self._t_imu: list[int] = []  # the IMU's stamps and integrated speed change of the last window (and a bit)
        self._dv_imu: list[float] = []
        self._dv = 0.0
        self._wheel: deque[tuple[int, float]] = deque()  # (t_ns, v) of the last window and averaging span
        # where the slip's span began: (t_ns, wheel speed, IMU dv there, direction of travel +-1)
        self._slip: tuple[int, float, float, int] | None = None
        self.began = False  # the last reading judged was the first of a slip

    @property
    def onset_ns(self) -> int | None:
        """Where the current slip's span began (its readings from there on belong to it), None outside a slip."""
        return self._slip[0] if self._slip is not None else None

    def add_imu(self, t_ns: int, f_forward_mps2: float) -> None:
        """One IMU sample: the specific force along the body's forward axis [m/s^2]."""
        f = float(f_forward_mps2)
        self._force.append((t_ns, f))
        self._force_sum += f
        while self._force[0][0] < t_ns - self.bias_window_ns:
            self._force_sum -= self._force.popleft()[1]
        if self._t_imu and t_ns - self._t_imu[-1] > self.average_ns:  # a gap: nothing is integrated across it
            self._t_imu.clear()
            self._dv_imu.clear()
            self._slip = None
        if self._t_imu:
            self._dv += (f - self._force_sum / len(self._force)) * (t_ns - self._t_imu[-1]) * 1e-9
        self._t_imu.append(t_ns)
        self._dv_imu.append(self._dv)
        span_ns = self.window_ns + self.average_ns
        if len(self._t_imu) > 1 and self._t_imu[1] < t_ns - 2 * span_ns:  # amortised trimming
            cut = max(0, bisect.bisect_left(self._t_imu, t_ns - span_ns) - 1)  # one sample before
            del self._t_imu[:cut], self._dv_imu[:cut]

    def _dv_at(self, t_ns: int) -> float:
        """The IMU's integrated speed change at `t_ns`, linear between samples, held beyond the ends."""
        t, dv = self._t_imu, self._dv_imu
        i = bisect.bisect_left(t, t_ns)
        if i == 0:
            return dv[0]
        if i == len(t):
            return dv[-1]
        w = (t_ns - t[i - 1]) / (t[i] - t[i - 1])
        return dv[i - 1] + w * (dv[i] - dv[i - 1])

    def slipping(self, t_ns: int, v_mps: float) -> bool:
        """One wheel reading [m/s]: True when it belongs to a slip (leave it out); `began` says whether it is the
        slip's first."""
        self.began = False
        self._wheel.append((t_ns, float(v_mps)))
        while self._wheel[0][0] <= t_ns - self.window_ns - self.average_ns:
            self._wheel.popleft()
        now_ns, then_ns = t_ns - self.average_ns // 2, t_ns - self.window_ns - self.average_ns // 2
        if not self._t_imu or self._t_imu[-1] < now_ns or self._t_imu[0] > then_ns:
            self._slip = None  # the IMU does not cover the span (start-up, a gap): the wheel is all there is
            return False
        if self._wheel[0][0] > t_ns - self.window_ns:
            return False  # not a window's worth of wheel readings yet
        v_now = fmean(v for t, v in self._wheel if t > t_ns - self.average_ns)
        if self._slip is None:
            v_then = fmean(v for t, v in self._wheel if t <= t_ns - self.window_ns)
            direction = (v_then > 0) - (v_then < 0)
            dv_then = self._dv_at(then_ns)
            shortfall = direction * ((v_now - v_then) - (self._dv_at(now_ns) - dv_then))
            if direction == 0 or shortfall >= -self.threshold_mps:
                return False
            self._slip = (then_ns, v_then, dv_then, direction)
            self.began = True
        t0, v0, dv0, direction = self._slip
        expected = v0 + self._dv_at(now_ns) - dv0
        if direction * (v_now - expected) >= -0.5 * self.threshold_mps or t_ns - t0 > self.max_ns:
            self._slip = None
            return False
        return True

