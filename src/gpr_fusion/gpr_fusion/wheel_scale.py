"""The wheel encoder's speed scale, calibrated against the IMU and GPR: a Kalman filter beside the graph.

The encoder's dominant error is its wheel-radius scale, constant for long stretches. In the graph
its 10 Hz wheel factors treat their error as white noise, so any number of them agree on the
wrong scale and outweigh the other sensors by orders of magnitude. This filter estimates
s = true forward speed / wheel reading, and the graph's wheel factors use s * v_wheel. Two sources
update it, each optional:

- **The IMU** (`add_speed_change`): from one window to the next (`speed_changes`), the change of
  mean speed that the forward specific force integrates to against the wheel's,

      dv_imu = s * dv_wheel + c * T + n,   n ~ N(0, accel_density^2 * 2T/3 + s^2 * var(dv_wheel)),

  with c the forward specific force that is no acceleration (the accelerometer's bias, gravity along
  a tilted axis): prior N(0, `imu_bias_sigma`^2), a random walk of density `imu_bias_walk`. Every
  start, stop and change of speed measures s; standing windows measure c.
- **GPR** (`add_gpr`): each GPR speed against the wheel's mean speed over the span the reader saw,

      v_gpr = (s + b) * v_wheel + n,   n ~ N(0, var_gpr).

  A reader of a B-scan pair sees the motion over the pair's whole block of traces, half a window
  beyond each end of its interval, so its speed is the block's mean; ``v_wheel`` is the wheel's
  mean over the same span (`window_pad_s` before the interval's start and after its end; at a
  zero-length interval's instant, interpolated, when the pad is 0). Against the wheel over the
  interval alone the block mean is a smoothed speed, and a smoothed speed regressed on the
  unsmoothed one has a slope below 1 wherever the cart speeds up or slows down: the filter would
  read the wheel's scale low (test_wheel_scale.py). ``b`` is GPR's own scale error, shared by all
  its speeds of a run (the wave speed it assumes, the ground it reads): prior N(0,
  `gpr_bias_sigma`^2), constant. Its reported variance covers the scatter of one speed, which
  averages out; b does not, so however many GPR speeds agree, s only moves the share
  sigma_s^2 / (sigma_s^2 + sigma_b^2) of the way to them (0 = GPR's scale taken as exact).

s itself is a random walk (density `random_walk`). With neither source s stays 1 (the wheel as
read). Bounded cost: O(1) per observation plus a wheel history of `history_s`.

Chosen over a scale variable in the factor graph (tried: one per keyframe, per block, per minute,
each wheel factor constraining forward = S x wheel speed): that variable, shared by the wheel
factors of the whole window, made the fixed-lag smoother re-eliminate the window about once per
lag, which `gpr-loc bench --stage fusion` showed as a p99 update time several times the target (see
docs/DESIGN.md, section 4.8).
"""

from __future__ import annotations

import bisect
import math
from collections import deque

import numpy as np

from gpr_fusion.speed_changes import SpeedChange


class WheelScaleFilter:
    """Scale s of the wheel speed (prior 1 +- `prior_sigma`) from the IMU's speed changes and GPR speeds.

    `add_speed_change(change, accel_density)` updates s and the IMU's forward bias c (prior 0 +-
    `imu_bias_sigma`, random walk `imu_bias_walk`) with one pair of windows of `speed_changes.SpeedChanges`.
    `add_wheel(t_ns, v)` keeps the wheel speeds of the last `history_s`; `add_gpr(t0, t1, v, var)`
    updates s (and GPR's shared scale error b, prior 0 +- `gpr_bias_sigma`) with a GPR speed over
    [t0, t1], read from traces `window_pad_s` beyond each end, where the wheel's mean speed over
    [t0 - pad, t1 + pad] is at least `min_speed_mps` (else no scale information); innovations beyond
    `gate_sigmas` (0: none) are refused. A GPR speed that arrives before the wheel has covered its span
    waits (`pending`) and is used by the first wheel speed stamped at or after the span's end. Stamps are
    int ns.
    """

    def __init__(
        self, *, prior_sigma: float, random_walk: float, history_s: float, min_speed_mps: float, gate_sigmas: float,
        gpr_bias_sigma: float = 0.0, window_pad_s: float = 0.0, imu_bias_sigma: float = 0.1,
        imu_bias_walk: float = 0.0,
    ) -> None:
        self.prior_sigma = float(prior_sigma)
        self.imu_bias_sigma = float(imu_bias_sigma)
        self.imu_bias_walk = float(imu_bias_walk)
        self.gpr_bias_sigma = float(gpr_bias_sigma)
        self.random_walk = float(random_walk)
        self.history_ns = int(round(history_s * 1e9))
        self.min_speed_mps = float(min_speed_mps)
        self.gate_sigmas = float(gate_sigmas)
        self.pad_ns = int(round(window_pad_s * 1e9))
        self.reset()

    def reset(self) -> None:
        """Back to the prior; the wheel history is cleared."""
        self.scale = 1.0
        self.gpr_bias = 0.0
        self.imu_bias = 0.0
        self._cov = np.diag([self.prior_sigma**2, self.gpr_bias_sigma**2, self.imu_bias_sigma**2])  # of (s, b, c)
        self.used = self.refused = 0  # GPR speeds
        self.imu_used = self.imu_refused = 0  # speed changes
        self._t_ns: int | None = None
        self._wheel_t: deque[int] = deque()
        self._wheel_v: deque[float] = deque()
        self._pending: deque[tuple[int, int, float, float]] = deque()

    @property
    def pending(self) -> int:
        """GPR speeds waiting for the wheel to cover their span."""
        return len(self._pending)

    @property
    def variance(self) -> float:
        """Variance of the scale estimate."""
        return float(self._cov[0, 0])

    @property
    def sigma(self) -> float:
        """Standard deviation of the scale estimate."""
        return math.sqrt(self.variance)

    def add_wheel(self, t_ns: int, v_mps: float) -> None:
        """One wheel speed (stamps increasing)."""
        self._wheel_t.append(int(t_ns))
        self._wheel_v.append(float(v_mps))
        while self._wheel_t and self._wheel_t[0] < t_ns - self.history_ns:
            self._wheel_t.popleft()
            self._wheel_v.popleft()
        if self._pending:
            waiting, ready = deque(), []
            for obs in self._pending:
                (ready if self._covered(obs[1]) else waiting).append(obs)
            self._pending = waiting
            for obs in ready:
                self._update(*obs)

    def _covered(self, t_end_ns: int) -> bool:
        """Whether the wheel speeds reach the end of the span of a GPR speed over an interval ending at t_end."""
        return bool(self._wheel_t) and self._wheel_t[-1] >= t_end_ns + self.pad_ns

    def wheel_mean_mps(self, t_start_ns: int, t_end_ns: int) -> float | None:
        """Mean wheel speed of the samples in (t_start, t_end]; for a zero-length window (a GPR message
        carries only its midpoint stamp) the wheel speed linearly interpolated at that instant, which for
        a speed changing linearly over the GPR pair's window equals the window's mean. None when the
        history does not cover the window."""
        stamps = self._wheel_t
        if not stamps or stamps[0] > t_start_ns or stamps[-1] < t_end_ns:
            return None
        if t_end_ns == t_start_ns:
            hi = bisect.bisect_left(stamps, t_end_ns)
            if stamps[hi] == t_end_ns:  # hi > 0 otherwise: stamps[0] <= t_end_ns
                return self._wheel_v[hi]
            t0, t1 = stamps[hi - 1], stamps[hi]
            v0, v1 = self._wheel_v[hi - 1], self._wheel_v[hi]
            return v0 + (v1 - v0) * (t_end_ns - t0) / (t1 - t0)
        lo = bisect.bisect_right(stamps, t_start_ns)
        hi = bisect.bisect_right(stamps, t_end_ns)
        if hi <= lo:
            return None
        return float(np.mean([self._wheel_v[j] for j in range(lo, hi)]))

    def add_gpr(self, t_start_ns: int, t_end_ns: int, v_fwd_mps: float, variance_m2ps2: float) -> bool:
        """Update s with one GPR speed; True when it was used now (False: no scale information, refused, or
        waiting for the wheel to cover its span)."""
        if not self._covered(t_end_ns):
            self._pending.append((int(t_start_ns), int(t_end_ns), float(v_fwd_mps), float(variance_m2ps2)))
            while len(self._pending) > 1 and self._pending[0][1] < self._pending[-1][1] - self.history_ns:
                self._pending.popleft()  # a wheel that stopped publishing: keep at most a history's worth
            return False
        return self._update(t_start_ns, t_end_ns, v_fwd_mps, variance_m2ps2)

    def _predict(self, t_ns: int) -> np.ndarray:
        """The covariance of (s, b, c) carried forward to `t_ns` by the random walks (the clock does not go back)."""
        cov = self._cov.copy()
        if self._t_ns is not None and t_ns > self._t_ns:
            dt_s = (t_ns - self._t_ns) * 1e-9
            cov[0, 0] += self.random_walk**2 * dt_s
            cov[2, 2] += self.imu_bias_walk**2 * dt_s
        return cov

    def _correct(self, t_ns: int, cov: np.ndarray, h: np.ndarray, innovation: float, noise_var: float) -> bool:
        """The Kalman update with measurement row `h` (3,); False when the gate refuses it."""
        ph = cov @ h
        s_var = float(h @ ph) + noise_var
        if self.gate_sigmas > 0.0 and innovation**2 > self.gate_sigmas**2 * s_var:
            return False
        gain = ph / s_var
        self.scale += float(gain[0]) * innovation
        self.gpr_bias += float(gain[1]) * innovation
        self.imu_bias += float(gain[2]) * innovation
        self._cov = cov - np.outer(gain, ph)
        self._t_ns = t_ns if self._t_ns is None else max(self._t_ns, t_ns)
        return True

    def add_speed_change(self, change: SpeedChange, accel_density: float) -> bool:
        """Update s and c with one pair of windows; `accel_density` is the accelerometer's white-noise density
        [m/s^2/sqrt(Hz)]. True when it was used (False: refused by the gate)."""
        cov = self._predict(change.t_end_ns)
        h = np.array([change.dv_wheel_mps, 0.0, change.dt_s])
        innovation = change.dv_imu_mps - (self.scale * change.dv_wheel_mps + self.imu_bias * change.dt_s)
        noise_var = accel_density**2 * change.imu_noise_s + self.scale**2 * change.dv_wheel_var_m2ps2
        used = self._correct(change.t_end_ns, cov, h, innovation, noise_var)
        self.imu_used += used
        self.imu_refused += not used
        return used

    def _update(self, t_start_ns: int, t_end_ns: int, v_fwd_mps: float, variance_m2ps2: float) -> bool:
        v_wheel = self.wheel_mean_mps(t_start_ns - self.pad_ns, t_end_ns + self.pad_ns)
        if v_wheel is None or abs(v_wheel) < self.min_speed_mps:
            return False
        cov = self._predict(t_end_ns)
        innovation = float(v_fwd_mps) - (self.scale + self.gpr_bias) * v_wheel
        if not self._correct(t_end_ns, cov, np.array([v_wheel, v_wheel, 0.0]), innovation, float(variance_m2ps2)):
            self.refused += 1
            return False
        self.used += 1
        return True
