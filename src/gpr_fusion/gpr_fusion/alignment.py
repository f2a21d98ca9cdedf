"""Start-up: roll and pitch from gravity, gyro bias from a static window, first-keyframe priors."""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from gpr_fusion.config import FusionConfig


@dataclass(frozen=True)
class GravityAlignment:
    """Result of `align_gravity`: `R_odom_body` (yaw as given), gyro bias (3,), static flag, and
    the window's length (the span its gyro mean averages)."""

    R_odom_body: gtsam.Rot3
    gyro_bias_radps: np.ndarray
    static: bool
    mean_accel_mps2: np.ndarray
    window_s: float = 0.0


def tilt_from_specific_force(f_body_mps2: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) in rad such that `Rᵀ [0, 0, g]` points along the (3,) specific force at rest."""
    fx, fy, fz = (float(x) for x in f_body_mps2)
    roll = float(np.arctan2(fy, fz))
    pitch = float(np.arctan2(-fx, np.hypot(fy, fz)))
    return roll, pitch


def align_gravity(
    accel_mps2: np.ndarray,
    gyro_radps: np.ndarray,
    *,
    static_accel_std_mps2: float,
    static_gyro_std_radps: float,
    yaw_rad: float = 0.0,
    window_s: float = 0.0,
) -> GravityAlignment:
    """Orientation from the mean specific force of (n, 3) accel samples; gyro bias if static.

    The window is static when every axis' sample std is below the given limits; then the mean
    gyro (n, 3) is the gyro bias, otherwise the bias is zero.
    """
    accel = np.asarray(accel_mps2, dtype=float).reshape(-1, 3)
    gyro = np.asarray(gyro_radps, dtype=float).reshape(-1, 3)
    mean_accel = accel.mean(axis=0)
    static = bool(
        accel.std(axis=0).max() <= static_accel_std_mps2 and gyro.std(axis=0).max() <= static_gyro_std_radps
    )
    roll, pitch = tilt_from_specific_force(mean_accel)
    gyro_bias = gyro.mean(axis=0) if static else np.zeros(3)
    return GravityAlignment(
        R_odom_body=gtsam.Rot3.Ypr(yaw_rad, pitch, roll),
        gyro_bias_radps=gyro_bias,
        static=static,
        mean_accel_mps2=mean_accel,
        window_s=float(window_s),
    )


def gyro_bias_prior_sigma(config: FusionConfig, window_s: float) -> float:
    """Sigma [rad/s] of the gyro bias measured as the mean of a static window `window_s` long.

    The mean's white-noise standard error, density / sqrt(window), and the floor
    `init_gyro_bias_sigma_radps` (what white noise leaves out: a bias that moves, vibration)
    added in quadrature. Too loose a prior leaves the bias to the first standstill, and
    each stationary update then turns the whole window's heading (a sideways jump of the newest
    pose far from the origin).
    """
    se = config.imu_gyro_noise_density / np.sqrt(max(window_s, 1e-3))
    return float(np.hypot(se, config.init_gyro_bias_sigma_radps))


def initial_priors(
    config: FusionConfig,
    alignment: GravityAlignment,
    *,
    k: int,
    position_m: np.ndarray,
    v_fwd_mps: float,
) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values]:
    """Prior factors and values of the first keyframe k of a graph (keys X(k), V(k), B(k)).

    Pose: the aligned orientation at `position_m` (3,); velocity `R [v_fwd, 0, 0]` (the latest
    wheel speed); bias: the static gyro mean, zero accel. The sigmas are the static or the
    moving ones of `config`, whichever the start-up window was; a static window's gyro-bias
    sigma is `gyro_bias_prior_sigma`.
    """
    c = config
    static = alignment.static and abs(v_fwd_mps) < 0.05
    tilt = c.init_tilt_sigma_rad if alignment.static else c.init_tilt_sigma_moving_rad
    sig_v = c.init_velocity_sigma_mps if static else c.init_velocity_sigma_moving_mps
    sig_bg = gyro_bias_prior_sigma(c, alignment.window_s) if alignment.static else c.init_gyro_bias_sigma_moving_radps
    pose0 = gtsam.Pose3(alignment.R_odom_body, np.asarray(position_m, dtype=float))
    v0 = alignment.R_odom_body.matrix() @ np.array([v_fwd_mps, 0.0, 0.0])
    bias0 = gtsam.imuBias.ConstantBias(np.zeros(3), alignment.gyro_bias_radps)
    sig_pose = np.array([tilt, tilt, c.init_yaw_sigma_rad] + [c.init_position_sigma_m] * 3)
    sig_bias = np.array([c.init_accel_bias_sigma_mps2] * 3 + [sig_bg] * 3)
    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.PriorFactorPose3(X(k), pose0, gtsam.noiseModel.Diagonal.Sigmas(sig_pose)))
    graph.add(gtsam.PriorFactorVector(V(k), v0, gtsam.noiseModel.Isotropic.Sigma(3, sig_v)))
    graph.add(gtsam.PriorFactorConstantBias(B(k), bias0, gtsam.noiseModel.Diagonal.Sigmas(sig_bias)))
    values = gtsam.Values()
    values.insert(X(k), pose0)
    values.insert(V(k), v0)
    values.insert(B(k), bias0)
    return graph, values
