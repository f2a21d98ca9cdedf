"""The keyframe builder: the factors and initial values of one keyframe interval (k-1, k].

- `CombinedImuFactor(X, V, X', V', B, B')`: IMU preintegration and the bias random walk in one factor (it keeps
  the correlation between the preintegrated motion and the bias drift, and is one factor fewer to relinearize);
  the new keyframe's initial values are the IMU prediction.
- A wheel factor on the full body velocity, interpolated inside the interval at the mean stamp of its wheel
  samples: forward = their mean speed times the wheel scale, lateral = vertical = 0 (the non-holonomic
  constraint). An interval without wheel data gets the non-holonomic rows alone, on keyframe k.
- While the wheel reads standstill through the interval, a zero angular-rate update of the gyro bias.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from gpr_fusion.config import FusionConfig
from gpr_fusion.factors import interpolation_alpha, non_holonomic_factor, wheel_factor
from gpr_fusion.imu import ImuInterval

_FREE_ACCEL_BIAS_SIGMA = 1e3  # m/s^2: a stationary update says nothing about the accelerometer bias


@dataclass(frozen=True)
class Keyframe:
    """The newest keyframe's state as solved. `t_s`: its smoother stamp."""

    index: int
    t_ns: int
    t_s: float
    pose: gtsam.Pose3
    velocity: np.ndarray
    bias: gtsam.imuBias.ConstantBias


@dataclass(frozen=True)
class KeyframeStep:
    """One keyframe on its way into the smoother: what the update's estimate and stats are made of.

    `held`: the (accel, gyro) sample held into the next interval; `mean_gyro_radps` (3,): the interval's mean rate;
    `gpr`: (GPR factors attached, GPR observations too late for the window).
    """

    k: int
    t_ns: int
    t_s: float
    reason: str
    t_perf: tuple[float, float]
    held: tuple[np.ndarray, np.ndarray] | None
    mean_gyro_radps: np.ndarray
    interval_s: float
    imu_samples: int
    imu_gap: bool = False
    wheel_samples: int = 0
    gpr: tuple[int, int] = (0, 0)


class WheelQueue:
    """Wheel samples (t_ns, forward speed m/s, variance (m/s)^2) newer than the newest keyframe."""

    def __init__(self) -> None:
        self.samples: list[tuple[int, float, float]] = []

    def append(self, t_ns: int, v_fwd_mps: float, variance: float) -> None:
        self.samples.append((t_ns, v_fwd_mps, variance))

    def standing_between(self, t0_ns: int, t1_ns: int, still_speed_mps: float) -> bool:
        """Whether the wheel read standstill through (t0, t1]: at least two readings, all of them still."""
        speeds = [w[1] for w in self.samples if t0_ns < w[0] <= t1_ns]
        return len(speeds) >= 2 and max(abs(v) for v in speeds) <= still_speed_mps

    def drop_from(self, t_ns: int) -> int:
        """Drop the samples at or after `t_ns`; how many."""
        n = len(self.samples)
        self.samples = [w for w in self.samples if w[0] < t_ns]
        return n - len(self.samples)

    def take_until(self, t_ns: int) -> list[tuple[int, float, float]]:
        """The samples up to `t_ns`, removed from the queue."""
        used = [w for w in self.samples if w[0] <= t_ns]
        self.samples = [w for w in self.samples if w[0] > t_ns]
        return used


def imu_step(prev: Keyframe, k: int, pim: gtsam.PreintegratedCombinedMeasurements,
             ) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values]:
    """The IMU factor from `prev` to keyframe k and k's initial values (the IMU prediction)."""
    i = prev.index
    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.CombinedImuFactor(X(i), V(i), X(k), V(k), B(i), B(k), pim))
    nav = pim.predict(gtsam.NavState(prev.pose, prev.velocity), prev.bias)
    values = gtsam.Values()
    values.insert(X(k), nav.pose())
    values.insert(V(k), np.asarray(nav.velocity()))
    values.insert(B(k), prev.bias)
    return graph, values


def interval_wheel_factor(
    c: FusionConfig, used: Sequence[tuple[int, float, float]], prev: Keyframe, k: int, t_ns: int, scale: float,
) -> gtsam.CustomFactor:
    """The wheel factor of the interval (prev, k] from its wheel samples, or the non-holonomic rows without any."""
    if not used:
        sigmas = np.array([c.wheel_lateral_sigma_mps, c.wheel_vertical_sigma_mps])
        return non_holonomic_factor(X(k), V(k), sigmas)
    n = len(used)
    t_mean_ns = prev.t_ns + sum(w[0] - prev.t_ns for w in used) // n
    alpha = interpolation_alpha(t_mean_ns, prev.t_ns, t_ns)
    # Not divided by the sample count: wheel errors (slip, scale) are correlated in time.
    sigma_fwd = max(c.wheel_forward_sigma_scale * math.sqrt(sum(w[2] for w in used) / n),
                    c.wheel_forward_sigma_min_mps)
    sigmas = np.array([sigma_fwd, c.wheel_lateral_sigma_mps, c.wheel_vertical_sigma_mps])
    v_wheel = scale * sum(w[1] for w in used) / n
    return wheel_factor((X(prev.index), X(k)), (V(prev.index), V(k)), alpha, v_wheel, sigmas)


def stationary_bias_factor(
    c: FusionConfig, prev: Keyframe, k: int, interval: ImuInterval, dt_s: float
) -> gtsam.PriorFactorConstantBias | None:
    """Zero angular-rate update: the mean gyro over a standing interval is the gyro bias, to the white noise's
    sigma over the interval (density / sqrt(dt)); the accelerometer part is left free. None when the mean rate is
    too far from the current bias (the cart turns in place)."""
    mean_gyro = interval.mean_gyro_radps()
    if np.linalg.norm(mean_gyro - prev.bias.gyroscope()) > c.stationary_max_rate_radps:
        return None
    sigma = c.imu_gyro_noise_density / math.sqrt(max(dt_s, 1e-3))
    noise = gtsam.noiseModel.Diagonal.Sigmas(np.array([_FREE_ACCEL_BIAS_SIGMA] * 3 + [sigma] * 3))
    measured = gtsam.imuBias.ConstantBias(prev.bias.accelerometer(), mean_gyro)
    return gtsam.PriorFactorConstantBias(B(k), measured, noise)


@dataclass(frozen=True)
class IntervalFactors:
    """The factors and initial values of one keyframe interval; `wheel_used`: the wheel samples its wheel factor
    averaged, `wheel_at`: that factor's position in `graph`; `stationary`: the counter of its zero-rate update
    ("stationary_updates" or "stationary_skipped_rate"), or None when the wheel did not stand through the interval."""

    graph: gtsam.NonlinearFactorGraph
    values: gtsam.Values
    wheel_used: tuple[tuple[int, float, float], ...]
    wheel_at: int
    stationary: str | None


def interval_factors(
    c: FusionConfig, prev: Keyframe, k: int, t_ns: int, interval: ImuInterval,
    pim: gtsam.PreintegratedCombinedMeasurements, imu_gap: bool, wheel: WheelQueue, scale: float,
) -> IntervalFactors:
    """Everything keyframe k adds for the interval (prev, k]: the IMU factor, the wheel factor from the queue's
    samples up to `t_ns` (taken from it) at wheel scale `scale`, and a zero-rate update if the wheel stood."""
    graph, values = imu_step(prev, k, pim)
    standing = c.stationary_gyro_bias and wheel.standing_between(prev.t_ns, t_ns, c.still_speed_mps)
    used = wheel.take_until(t_ns)
    wheel_at = graph.size()
    graph.add(interval_wheel_factor(c, used, prev, k, t_ns, scale))
    stationary = None
    if standing and not imu_gap and interval.n_samples >= 2:
        factor = stationary_bias_factor(c, prev, k, interval, (t_ns - prev.t_ns) * 1e-9)
        stationary = "stationary_updates" if factor is not None else "stationary_skipped_rate"
        if factor is not None:
            graph.add(factor)
    return IntervalFactors(graph, values, tuple(used), wheel_at, stationary)
