"""Start-up: the window of IMU samples a graph starts (or restarts) from, and when it closes.

The window grows while a recent wheel reading says the cart stands still and the gyro agrees, up to
`init_max_imu_samples`; without a wheel encoder (or with a stale one) it closes at `init_imu_samples`. When it
closes because the wheel started turning, the samples after the last standstill reading are motion: they stay out
of the gravity and gyro-bias averages and go into the first keyframe interval instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpr_fusion.alignment import GravityAlignment, align_gravity
from gpr_fusion.config import FusionConfig

WHEEL_FOR_INIT_NS = 500_000_000
"""A wheel sample this recent sets the initial speed and may keep the window open."""
_RECENT_GYRO_SAMPLES = 40  # the window's last samples compared with its mean (0.2 s at 200 Hz)

ImuSample = tuple[int, np.ndarray, np.ndarray]
"""(t_ns, accel (3,) m/s^2, gyro (3,) rad/s) in base_link's axes."""


@dataclass(frozen=True)
class Origin:
    """The last good keyframe before a failure reset: stamp, odom position (3,) and velocity (3,), yaw, yaw rate."""

    t_ns: int
    p_odom_m: np.ndarray
    v_odom_mps: np.ndarray
    yaw_rad: float
    yaw_rate_radps: float


def origin_at(origin: Origin | None, t_ns: int, max_gap_s: float) -> tuple[np.ndarray, float]:
    """Where a (re-)initialised graph starts, (position (3,), yaw): the odom origin, or the last good keyframe
    before a failure, carried to `t_ns` at constant velocity if that is at most `max_gap_s` later."""
    if origin is None:
        return np.zeros(3), 0.0
    dt_s = (t_ns - origin.t_ns) * 1e-9
    if not 0.0 <= dt_s <= max_gap_s:
        return origin.p_odom_m, origin.yaw_rad
    return origin.p_odom_m + origin.v_odom_mps * dt_s, origin.yaw_rad + origin.yaw_rate_radps * dt_s


@dataclass(frozen=True)
class Startup:
    """A closed start-up window: what the first keyframe of a graph is built from.

    `accel_mps2`, `gyro_radps`: (n, 3) samples of the window; `held`: its last (accel, gyro), held into the first
    interval; `moving`: the samples after the last standstill reading, for the first interval.
    """

    t_ns: list[int]
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    v_fwd_mps: float
    moving: list[ImuSample]

    @property
    def t0_ns(self) -> int:
        """The first keyframe's stamp: the window's last sample's."""
        return self.t_ns[-1]

    @property
    def held(self) -> tuple[np.ndarray, np.ndarray]:
        return self.accel_mps2[-1], self.gyro_radps[-1]

    @property
    def span_s(self) -> float:
        """Time from the first to the last sample (one 200 Hz sample period for a single sample)."""
        return (self.t_ns[-1] - self.t_ns[0]) * 1e-9 or 1.0 / 200.0

    def align(self, config: FusionConfig, yaw_rad: float) -> GravityAlignment:
        """Roll and pitch from gravity, the gyro bias if the window was static, at heading `yaw_rad`."""
        n = len(self.t_ns)
        return align_gravity(
            self.accel_mps2,
            self.gyro_radps,
            static_accel_std_mps2=config.init_static_accel_std_mps2,
            static_gyro_std_radps=config.init_static_gyro_std_radps,
            yaw_rad=yaw_rad,
            window_s=(self.t_ns[-1] - self.t_ns[0]) * 1e-9 * n / max(n - 1, 1),
        )


class StartupWindow:
    """The IMU samples collected while a graph initialises, with the wheel's last standstill reading."""

    def __init__(self, config: FusionConfig) -> None:
        self.config = config
        self.samples: list[ImuSample] = []
        self.still_ns: int | None = None  # the last wheel reading of standstill during start-up

    def add_wheel(self, t_ns: int, v_fwd_mps: float) -> None:
        if abs(v_fwd_mps) <= self.config.still_speed_mps:
            self.still_ns = t_ns

    def add_imu(self, sample: ImuSample, last_wheel: tuple[int, float] | None) -> bool:
        """Add one sample; True when the window is complete (it may not grow further)."""
        self.samples.append(sample)
        return len(self.samples) >= self.config.init_imu_samples and not self._may_grow(sample[0], last_wheel)

    def _may_grow(self, t_ns: int, last_wheel: tuple[int, float] | None) -> bool:
        c = self.config
        if len(self.samples) >= c.init_max_imu_samples or last_wheel is None:
            return False
        t_wheel_ns, v_mps = last_wheel
        if abs(t_ns - t_wheel_ns) > WHEEL_FOR_INIT_NS or abs(v_mps) > c.still_speed_mps:
            return False
        # turning in place leaves the wheel still: the recent gyro must agree with the window's mean
        recent = np.mean([s[2] for s in self.samples[-_RECENT_GYRO_SAMPLES:]], axis=0)
        window = np.mean([s[2] for s in self.samples], axis=0)
        return bool(np.linalg.norm(recent - window) <= c.stationary_max_rate_radps)

    def close(self, last_wheel: tuple[int, float] | None) -> Startup:
        """The window, without the motion after the wheel's last standstill reading when enough samples remain (and
        the motion is less than a keyframe's worth)."""
        c = self.config
        samples, moving = self.samples, []
        if self.still_ns is not None and last_wheel is not None and last_wheel[0] > self.still_ns:
            n_keep = sum(1 for s in samples if s[0] <= self.still_ns)
            if n_keep >= c.init_imu_samples and len(samples) - n_keep < c.keyframe_imu_samples:
                samples, moving = samples[:n_keep], samples[n_keep:]
        t0_ns = samples[-1][0]
        v_wheel = 0.0
        if last_wheel is not None and abs(t0_ns - last_wheel[0]) <= WHEEL_FOR_INIT_NS:
            v_wheel = last_wheel[1]
        return Startup(
            t_ns=[s[0] for s in samples],
            accel_mps2=np.array([s[1] for s in samples]),
            gyro_radps=np.array([s[2] for s in samples]),
            v_fwd_mps=v_wheel,
            moving=moving,
        )
