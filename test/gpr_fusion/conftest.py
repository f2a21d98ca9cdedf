"""A small noise-free kinematic IMU/wheel synthesizer for known planar motions.

The truth is integrated with the same discrete scheme as gtsam's preintegration (each IMU
sample held over its 5 ms step, rotation updated by Exp(ω dt)), and the specific force is
chosen so the velocity stays along the body x axis at every sample: the motion is exactly
non-holonomic and the IMU exactly consistent with it, so a correct estimator reproduces it
to round-off.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

from gpr_fusion import FusionEstimator, Update

G_MPS2 = 9.80665
T0_NS = 1_700_000_000_000_000_000  # an epoch-like start, as in a real bag
IMU_DT_NS = 5_000_000  # 200 Hz


@dataclass(frozen=True)
class Motion:
    """A synthesized run. Shapes: `t_ns` (n,), `accel_mps2`/`gyro_radps` (n, 3) IMU readings,
    `p_odom_m`/`v_odom_mps` (n, 3), `R_odom_body` (n, 3, 3), `speed_mps` (n,) forward speed."""

    t_ns: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    p_odom_m: np.ndarray
    v_odom_mps: np.ndarray
    R_odom_body: np.ndarray
    speed_mps: np.ndarray

    def index_of(self, t_ns: int) -> int:
        """Index of the IMU sample at `t_ns` (stamps are on the 5 ms grid)."""
        i = (t_ns - int(self.t_ns[0])) // IMU_DT_NS
        assert self.t_ns[i] == t_ns
        return int(i)

    def relative_position(self, i: int, origin: int) -> np.ndarray:
        """(3,) position at sample i in the frame of sample `origin` (where the odom frame starts)."""
        return self.R_odom_body[origin].T @ (self.p_odom_m[i] - self.p_odom_m[origin])


def synthesize(segments: Sequence[tuple[float, float, float]], *, t0_ns: int = T0_NS) -> Motion:
    """Segments of (duration s, forward acceleration m/s², yaw rate rad/s), from rest at the origin."""
    dt = IMU_DT_NS * 1e-9
    acc_fwd, yaw_rate = [], []
    for duration_s, a, w in segments:
        n = int(round(duration_s / dt))
        acc_fwd += [a] * n
        yaw_rate += [w] * n
    n = len(acc_fwd)
    speed = np.zeros(n + 1)
    R = np.zeros((n + 1, 3, 3))
    R[0] = np.eye(3)
    for i in range(n):
        speed[i + 1] = speed[i] + acc_fwd[i] * dt
        c, s = np.cos(yaw_rate[i] * dt), np.sin(yaw_rate[i] * dt)
        R[i + 1] = R[i] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    v = np.einsum("nij,nj->ni", R, np.stack([speed, np.zeros(n + 1), np.zeros(n + 1)], axis=1))
    g = np.array([0.0, 0.0, -G_MPS2])
    a_odom = (v[1:] - v[:-1]) / dt  # world acceleration held over each step
    accel = np.einsum("nji,nj->ni", R[:-1], a_odom - g)  # specific force in the body frame
    gyro = np.stack([np.zeros(n), np.zeros(n), np.array(yaw_rate)], axis=1)
    p = np.zeros((n + 1, 3))
    for i in range(n):
        p[i + 1] = p[i] + v[i] * dt + 0.5 * a_odom[i] * dt * dt
    t_ns = t0_ns + IMU_DT_NS * np.arange(n, dtype=np.int64)
    return Motion(t_ns, accel, gyro, p[:-1], v[:-1], R[:-1], speed[:-1])


def feed(
    estimator: FusionEstimator,
    motion: Motion,
    *,
    wheel_every: int = 4,
    wheel_variance: float = 1e-4,
    wheel_scale: float = 1.0,
    imu_mask: np.ndarray | None = None,
    tick_every: int | None = None,
    before_sample: Callable[[int], None] | None = None,
) -> Iterator[tuple[int, Update]]:
    """Feed IMU (where `imu_mask`) and wheel (every `wheel_every`-th sample, times `wheel_scale`,
    before the IMU of the same stamp) in stamp order, ticking the clock every `tick_every`
    samples and calling `before_sample(i)` first; yields (sample index, update) per update: what was published,
    with the stats of its keyframe's solve where that ran after the publication (`Update.pending`)."""
    for i in range(len(motion.t_ns)):
        t = int(motion.t_ns[i])
        if before_sample is not None:
            before_sample(i)
        if wheel_every and i % wheel_every == 0:
            estimator.add_wheel(t, wheel_scale * float(motion.speed_mps[i]), wheel_variance)
        if imu_mask is None or imu_mask[i]:
            update = estimator.add_imu(t, motion.accel_mps2[i], motion.gyro_radps[i])
            if update is not None and update.pending:
                solved = estimator.solve_pending()
                update = Update(update.estimate, solved.stats) if solved is not None else update
            if update is not None:
                yield i, update
        if tick_every and i % tick_every == 0:
            update = estimator.tick(t)
            if update is not None:
                yield i, update


def noisy(motion: Motion, seed: int = 7, *, accel_sigma: float = 0.1, gyro_sigma: float = 0.03,
          speed_sigma: float = 0.02) -> Motion:
    """`motion` with white noise on every accel and gyro sample and on the wheel speed (sigmas in m/s², rad/s,
    m/s)."""
    rng = np.random.default_rng(seed)
    return Motion(
        motion.t_ns,
        motion.accel_mps2 + rng.normal(0.0, accel_sigma, motion.accel_mps2.shape),
        motion.gyro_radps + rng.normal(0.0, gyro_sigma, motion.gyro_radps.shape),
        motion.p_odom_m, motion.v_odom_mps, motion.R_odom_body,
        motion.speed_mps + rng.normal(0.0, speed_sigma, motion.speed_mps.shape),
    )


def max_position_error_m(motion: Motion, updates: list[tuple[int, Update]]) -> float:
    """Largest distance between the updates' positions and the truth in the odom frame,
    which starts at the first update's sample."""
    origin = updates[0][0]
    return max(
        float(np.linalg.norm(u.estimate.p_odom_m - motion.relative_position(i, origin))) for i, u in updates
    )


STRAIGHT = [(1.0, 0.0, 0.0), (2.0, 0.5, 0.0), (55.0, 0.0, 0.0), (2.0, -0.5, 0.0)]
TURN = [(1.0, 0.0, 0.0), (2.0, 0.4, 0.0), (10.0, 0.0, 0.3), (5.0, 0.0, 0.0), (12.0, 0.1, -0.4),
        (10.0, -0.08, 0.0), (20.0, 0.0, 0.25)]
STOP = [(1.0, 0.0, 0.0), (2.0, 0.5, 0.0), (15.0, 0.0, 0.2), (2.0, -0.5, 0.0), (10.0, 0.0, 0.0),
        (4.0, 0.25, 0.0), (15.0, 0.0, -0.2), (2.0, -0.5, 0.0), (9.0, 0.0, 0.0)]


@pytest.fixture(scope="session")
def motions() -> dict[str, Motion]:
    """The three known motions of 60 s: straight line, turns, stop-and-go."""
    return {"straight": synthesize(STRAIGHT), "turn": synthesize(TURN), "stop": synthesize(STOP)}


@pytest.fixture(scope="session")
def synth() -> SimpleNamespace:
    """This module's synthesizer for the tests (pytest's importlib mode cannot import conftest)."""
    return SimpleNamespace(
        synthesize=synthesize, feed=feed, noisy=noisy, max_position_error_m=max_position_error_m, Motion=Motion,
        IMU_DT_NS=IMU_DT_NS, STRAIGHT=STRAIGHT, TURN=TURN, STOP=STOP,
    )
