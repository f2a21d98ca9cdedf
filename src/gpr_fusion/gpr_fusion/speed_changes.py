"""The wheel's change of speed against the IMU's, window by window: what calibrates the wheel's scale.

A wheel whose radius reads 3 % short reads every change of speed 3 % short as well, while the accelerometer
measures the change itself. Time is cut into windows of `window_s` on a fixed grid from the first wheel reading,
and each two windows that follow each other, [t0, t1] and [t1, t2], give one pair:

- the wheel's change of mean speed ``dv_wheel``: its mean speed over the second window less that over the first
  (each the integral of its readings by the trapezoid rule, divided by the window's length);
- the IMU's ``dv_imu``: the same difference for the speed that the body-frame forward specific force integrates
  to, each sample held until the next as the graph's preintegration holds it. Whatever the cart's speed at t0,
  it cancels: the difference is the force weighted by a triangle, sum of f(t) (T - |t - t1|) dt / T.

So ``dv_imu = s * dv_wheel + c * T + noise`` with s the wheel's scale (true speed / reading), c the forward
specific force that is no acceleration (the accelerometer's bias, gravity along a tilted axis), both slow, and an
IMU white noise of variance density^2 * 2T/3 (``imu_noise_s``); `wheel_scale.WheelScaleFilter.add_speed_change`
estimates s and c. Mean speeds over whole windows use every reading and no instant's value, so the pairing is
exact for any speed profile (a kink included), where the ends' speeds would not be. Pairs do not overlap, so their
noises are independent.

A pair is given out only when nothing spoils it:

- the IMU covers it without a gap longer than `max_gap_s` (nothing is integrated across one);
- the wheel's readings cover it with none further apart than `max_gap_s` (the readings the slip detector leaves
  out, or a wheel that stopped publishing);
- no slip (`slip`) begins within `hold_s` after its end: the slip detector sees a slip's onset only a window of its
  own after it began, and the readings it let through before then read short. A pair is held back that long.

Bounded cost: O(1) per sample. Readings arrive in stamp order (the estimator's order). Stamps are int ns.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class SpeedChange:
    """One pair of windows over [t_start_ns, t_end_ns]: the change of the wheel's and of the IMU's mean forward
    speed from the first window to the second [m/s], the window's length ``dt_s``, the IMU noise's variance per
    squared noise density ``imu_noise_s`` [s] and the variance of ``dv_wheel`` from the readings' own variances
    [m^2/s^2]."""

    t_start_ns: int
    t_end_ns: int
    dv_wheel_mps: float
    dv_imu_mps: float
    dt_s: float
    imu_noise_s: float
    dv_wheel_var_m2ps2: float


class SpeedChanges:
    """Pairs the wheel's and the IMU's change of mean forward speed over windows (`add_imu`, `add_wheel`, `slip`,
    `ready`)."""

    def __init__(self, *, window_s: float, max_gap_s: float, hold_s: float) -> None:
        if not 0.0 < max_gap_s < window_s:
            raise ValueError(f"max_gap_s ({max_gap_s}) must be positive and below window_s ({window_s})")
        self.window_ns = int(round(window_s * 1e9))
        self.max_gap_ns = int(round(max_gap_s * 1e9))
        self.hold_ns = int(round(hold_s * 1e9))
        self.reset()

    def reset(self) -> None:
        """Forget everything (a restart of the estimator)."""
        # the IMU's samples of about the last window: (t_ns, force held from there, the speed and the distance it
        # integrated to there (from an arbitrary start; only differences count), segment between gaps)
        self._imu: deque[tuple[int, float, float, float, int]] = deque()
        self._segment = 0
        self._imu_edge: tuple[float, int] | None = None  # the IMU's distance and segment at the last edge
        self._wheel: tuple[int, float, float] | None = None  # the last reading (t_ns, v, variance)
        self._wheel_x = self._wheel_var = 0.0  # the wheel's distance since the last edge and its variance
        self._wheel_ok = False  # readings since the last edge without a gap
        self._edge_ns: int | None = None  # the last edge; the next one is a window later
        self._first: tuple[int, float, float, float] | None = None  # a pair's first window (t0, wheel, var, imu)
        self._held: deque[SpeedChange] = deque()  # finished pairs waiting out hold_s
        self._ready: list[SpeedChange] = []

    def add_imu(self, t_ns: int, f_forward_mps2: float) -> None:
        """One IMU sample: the specific force along the body's forward axis [m/s^2]."""
        f = float(f_forward_mps2)
        if not self._imu:
            self._imu.append((t_ns, f, 0.0, 0.0, self._segment))
            return
        t, f_held, v, x, segment = self._imu[-1]
        if t_ns - t > self.max_gap_ns:  # a gap: nothing is integrated across it
            self._segment += 1
            self._imu.append((t_ns, f, 0.0, 0.0, self._segment))
        else:
            dt = (t_ns - t) * 1e-9
            self._imu.append((t_ns, f, v + f_held * dt, x + v * dt + 0.5 * f_held * dt * dt, segment))
        while len(self._imu) > 2 and self._imu[1][0] <= t_ns - self.window_ns:
            self._imu.popleft()

    def _imu_distance_at(self, t_ns: int) -> tuple[float, int] | None:
        """The IMU's integrated distance at `t_ns` and its segment, from the last sample at or before it (its force
        held); None where there is none, or the IMU was silent for longer than a gap since."""
        sample = next((s for s in reversed(self._imu) if s[0] <= t_ns), None)  # the wheel lags the IMU a little
        if sample is None or t_ns - sample[0] > self.max_gap_ns:
            return None
        t, f, v, x, segment = sample
        dt = (t_ns - t) * 1e-9
        return x + v * dt + 0.5 * f * dt * dt, segment

    def add_wheel(self, t_ns: int, v_mps: float, variance_m2ps2: float) -> None:
        """One wheel reading the graph uses (not a slip's): speed [m/s] and its variance [m^2/s^2]."""
        v, var = float(v_mps), float(variance_m2ps2)
        if self._edge_ns is None:
            self._edge_ns, self._wheel, self._wheel_ok = t_ns, (t_ns, v, var), True
            self._imu_edge = self._imu_distance_at(t_ns)
            return
        last = self._wheel
        gap = last is not None and t_ns - last[0] > self.max_gap_ns  # every window this reading ends or enters
        if gap:
            self._wheel_ok = False
        while t_ns >= self._edge_ns + self.window_ns:  # close every edge this reading passes
            edge = self._edge_ns + self.window_ns
            self._close(edge, self._at(last, (t_ns, v, var), edge))
            self._wheel_ok = not gap
        self._step_wheel(self._wheel, (t_ns, v, var))  # from the last reading, or from the edge just closed
        self._wheel = (t_ns, v, var)
        self._release(t_ns)

    @staticmethod
    def _at(a: tuple[int, float, float] | None, b: tuple[int, float, float], t_ns: int) -> tuple[int, float, float]:
        """The reading linearly interpolated between a and b at `t_ns` (b itself without a)."""
        if a is None or b[0] == a[0]:
            return (t_ns, b[1], b[2])
        w = (t_ns - a[0]) / (b[0] - a[0])
        return (t_ns, a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]))

    def _step_wheel(self, a: tuple[int, float, float] | None, b: tuple[int, float, float]) -> None:
        if a is not None and b[0] > a[0]:
            dt = (b[0] - a[0]) * 1e-9
            self._wheel_x += 0.5 * (a[1] + b[1]) * dt
            self._wheel_var += 0.5 * (a[2] + b[2]) * dt * dt  # each reading's weight is its two half steps

    def _close(self, edge_ns: int, at_edge: tuple[int, float, float]) -> None:
        """The window ending at `edge_ns` is complete: `at_edge` is the wheel's reading interpolated there."""
        self._step_wheel(self._wheel, at_edge)
        imu, start = self._imu_distance_at(edge_ns), self._imu_edge
        t_s = self.window_ns * 1e-9
        if self._wheel_ok and imu is not None and start is not None and imu[1] == start[1]:
            window = (self._edge_ns, self._wheel_x / t_s, self._wheel_var / t_s**2, (imu[0] - start[0]) / t_s)
            if self._first is None:
                self._first = window
            else:
                t0, w1, var1, i1 = self._first
                _, w2, var2, i2 = window
                self._held.append(SpeedChange(t0, edge_ns, w2 - w1, i2 - i1, t_s, 2.0 * t_s / 3.0, var1 + var2))
                self._first = None
        else:
            self._first = None
        self._edge_ns, self._wheel, self._imu_edge = edge_ns, at_edge, imu
        self._wheel_x = self._wheel_var = 0.0
        self._wheel_ok = True

    def slip(self, t_ns: int) -> None:
        """A wheel reading at `t_ns` was a slip's: the pairs it may have spoilt are dropped."""
        self._first = None
        self._wheel_ok = False
        while self._held and self._held[-1].t_end_ns > t_ns - self.hold_ns:
            self._held.pop()
        self._release(t_ns)

    def _release(self, t_ns: int) -> None:
        while self._held and self._held[0].t_end_ns <= t_ns - self.hold_ns:
            self._ready.append(self._held.popleft())

    def ready(self) -> list[SpeedChange]:
        """The pairs no slip can spoil any more, oldest first; each is given out once."""
        out, self._ready = self._ready, []
        return out
