"""Estimate assembly: the solved keyframe as an `Estimate` in ROS conventions, its sanity check, and the IMU-rate
prediction between keyframes."""

from __future__ import annotations

import time

import gtsam
import numpy as np

from gpr_fusion.config import FusionConfig
from gpr_fusion.continuity import ContinuousPose
from gpr_fusion.frames import pose_cov_ros, quat_xyzw, twist_cov_ros
from gpr_fusion.imu import ImuInterval
from gpr_fusion.keyframes import Keyframe, KeyframeStep
from gpr_fusion.state import Estimate, UpdateStats
from gpr_fusion.window import Solution


def problem_of(c: FusionConfig, sol: Solution) -> str | None:
    """Why a solution cannot be published (non-finite or absurd state or marginal), or None."""
    state = (sol.pose.matrix(), sol.velocity, sol.bias.vector())
    if not all(np.isfinite(x).all() for x in state):
        return "non-finite state"
    if sol.covs is not None and not all(np.isfinite(C).all() for C in sol.covs):
        return "non-finite marginal covariance"
    speed = float(np.linalg.norm(sol.velocity))
    if speed > c.sanity_max_speed_mps:
        return f"absurd speed {speed:.2f} m/s"
    bg = float(np.abs(sol.bias.gyroscope()).max())
    if bg > c.sanity_max_gyro_bias_radps:
        return f"absurd gyro bias {bg:.3f} rad/s"
    ba = float(np.abs(sol.bias.accelerometer()).max())
    if ba > c.sanity_max_accel_bias_mps2:
        return f"absurd accel bias {ba:.3f} m/s^2"
    return None


def keyframe_estimate(
    c: FusionConfig, step: KeyframeStep, sol: Solution, published: gtsam.Pose3, wheel_scale: float
) -> Estimate:
    """The estimate of a solved keyframe at the published (continuous) pose: velocity and covariances rotated into
    the published frame; the rate is the interval's mean gyro less the bias."""
    v_body = sol.pose.rotation().matrix().T @ sol.velocity
    R = published.rotation().matrix()
    omega = np.asarray(step.mean_gyro_radps) - sol.bias.gyroscope()
    if sol.covs is not None:
        cov_pose, cov_pose_v, cov_v, cov_bias = sol.covs
        cov_omega = (c.imu_gyro_noise_density**2 / max(step.interval_s, 1e-3)) * np.eye(3) + cov_bias[3:, 3:]
        cov_rot_v = np.empty((6, 6))
        cov_rot_v[:3, :3], cov_rot_v[:3, 3:] = cov_pose[:3, :3], cov_pose_v[:3, :]
        cov_rot_v[3:, :3], cov_rot_v[3:, 3:] = cov_pose_v[:3, :].T, cov_v
        pose_cov = pose_cov_ros(cov_pose, R)
        twist_cov = twist_cov_ros(cov_rot_v, cov_omega, R, v_body)
    else:
        pose_cov = twist_cov = np.full((6, 6), np.nan)
    return Estimate(
        t_ns=step.t_ns,
        p_odom_m=published.translation(),
        quat_xyzw=quat_xyzw(published.rotation()),
        v_odom_mps=R @ v_body,
        v_body_mps=v_body,
        omega_body_radps=omega,
        pose_cov_ros=pose_cov,
        twist_cov_ros=twist_cov,
        gyro_bias_radps=sol.bias.gyroscope(),
        accel_bias_mps2=sol.bias.accelerometer(),
        wheel_scale=wheel_scale,
    )


def predicted_estimate(
    state: Keyframe, interval: ImuInterval, continuity: ContinuousPose, last: Estimate, wheel_scale: float
) -> Estimate:
    """The IMU-rate prediction at the interval's newest sample from the last keyframe; its covariances are the last
    keyframe's (a lower bound)."""
    nav = interval.pim.predict(gtsam.NavState(state.pose, state.velocity), state.bias)
    pose = continuity.published_of(nav.pose())
    R = pose.rotation().matrix()
    v_odom = R @ (nav.attitude().matrix().T @ np.asarray(nav.velocity()))
    held = interval.held
    omega = (held[1] if held is not None else np.zeros(3)) - state.bias.gyroscope()
    return Estimate(
        t_ns=interval.last_sample_ns,
        p_odom_m=pose.translation(),
        quat_xyzw=quat_xyzw(pose.rotation()),
        v_odom_mps=v_odom,
        v_body_mps=R.T @ v_odom,
        omega_body_radps=omega,
        pose_cov_ros=last.pose_cov_ros,
        twist_cov_ros=last.twist_cov_ros,
        gyro_bias_radps=state.bias.gyroscope(),
        accel_bias_mps2=state.bias.accelerometer(),
        propagated=True,
        wheel_scale=wheel_scale,
    )


def update_stats(step: KeyframeStep, factors_added: int, sol: Solution, gpr_dropped: int, window_keyframes: int,
                 ) -> UpdateStats:
    """What the update of `step` did; its times run from `step.t_perf` to now."""
    return UpdateStats(
        t_ns=step.t_ns, keyframe_index=step.k, reason=step.reason,
        update_time_ms=(time.perf_counter() - step.t_perf[0]) * 1e3,
        update_cpu_ms=(time.process_time() - step.t_perf[1]) * 1e3,
        factors_added=factors_added, imu_samples=step.imu_samples, imu_gap=step.imu_gap,
        wheel_samples=step.wheel_samples, gpr_used=step.gpr[0], gpr_too_late=step.gpr[1],
        gpr_dropped=gpr_dropped, window_keyframes=window_keyframes, covariance_carried=sol.carried,
    )
