"""Output types of the estimator: frozen dataclasses of int-ns stamps and numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Estimate:
    """The state at one stamp, in ROS conventions (odom ENU-like, body FLU).

    Shapes: `p_odom_m` (3,), `quat_xyzw` (4,) orientation of body in odom, `v_odom_mps` (3,),
    `v_body_mps` (3,), `omega_body_radps` (3,) bias-corrected, `pose_cov_ros` (6, 6) ordered
    [x y z roll pitch yaw] with the translation block in the odom frame and the rotation block
    about the body axes, `twist_cov_ros` (6, 6) body frame [vx vy vz wx wy wz]. Covariances are
    NaN when covariance computation is off. `propagated` is True for IMU predictions: the
    IMU-rate ones between updates and a keyframe's published before its solve (their
    covariance is the last solved keyframe's). `wheel_scale`: the estimated
    ratio of true forward speed to the wheel's reading (1 where it is not estimated).
    """

    t_ns: int
    p_odom_m: np.ndarray
    quat_xyzw: np.ndarray
    v_odom_mps: np.ndarray
    v_body_mps: np.ndarray
    omega_body_radps: np.ndarray
    pose_cov_ros: np.ndarray
    twist_cov_ros: np.ndarray
    gyro_bias_radps: np.ndarray
    accel_bias_mps2: np.ndarray
    propagated: bool = False
    wheel_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "p_odom_m", "quat_xyzw", "v_odom_mps", "v_body_mps", "omega_body_radps",
            "pose_cov_ros", "twist_cov_ros", "gyro_bias_radps", "accel_bias_mps2",
        ):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @property
    def position_sigma_m(self) -> np.ndarray:
        """The position's standard deviation along odom x, y, z (3,) [m] (NaN without covariances)."""
        return np.sqrt(np.maximum(np.diag(self.pose_cov_ros)[:3], 0.0))


@dataclass(frozen=True)
class UpdateStats:
    """What one keyframe update did.

    `reason`: "init", "imu_count" or "timer"; `update_time_ms`: wall time of the whole update
    (factor building, smoother update, estimate and marginals), `update_cpu_ms` the process CPU
    time it took (the same on an idle core; less when the core is shared); `gpr_used`, `gpr_too_late`,
    `gpr_dropped`: GPR observations handled in this update; `covariance_carried`: the estimate
    carries the previous keyframe's marginals (updates that attach late GPR factors).
    """

    t_ns: int
    keyframe_index: int
    reason: str
    update_time_ms: float
    update_cpu_ms: float
    factors_added: int
    imu_samples: int
    imu_gap: bool
    wheel_samples: int
    gpr_used: int
    gpr_too_late: int
    gpr_dropped: int
    window_keyframes: int
    covariance_carried: bool = False


@dataclass(frozen=True)
class Update:
    """A keyframe's output: the estimate to publish at its stamp and the stats of its update.

    `stats` is None while the keyframe is still to be solved (`FusionConfig.odom_publish_before_solve`): `estimate`
    is then the IMU's prediction from the last solved keyframe, and `FusionEstimator.solve_pending` solves it.
    """

    estimate: Estimate
    stats: UpdateStats | None

    @property
    def pending(self) -> bool:
        """True when the keyframe's solve has not run yet."""
        return self.stats is None


@dataclass(frozen=True)
class ResetEvent:
    """A graph reset: when (stamp of the input that caused it), why, and how many so far."""

    t_ns: int
    reason: str
    count: int


@dataclass(frozen=True)
class TrajectoryHistory:
    """Keyframe poses: smoothed inside the window, final (as marginalised) before it.

    Shapes: `t_ns` (K,) int64, `p_odom_m` (K, 3), `quat_xyzw` (K, 4), `v_odom_mps` (K, 3).
    """

    t_ns: np.ndarray
    p_odom_m: np.ndarray
    quat_xyzw: np.ndarray
    v_odom_mps: np.ndarray
