"""The fusion configuration: one frozen dataclass, every field documented with unit and range.

Noise defaults are the Xsens MTi-30 data-sheet figures (continuous-time densities).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError
from gpr_fusion.factors import ROBUST_KERNELS


@dataclass(frozen=True)
class FusionConfig(Config):
    """Parameters of `FusionEstimator` (and of the fusion node, which declares them)."""

    component: ClassVar[str] = "gpr_fusion"

    use_gpr: bool = param(True, "fuse GPR forward-speed observations (false: IMU + wheel encoder only)")

    # Mounting (REP-105 extrinsics of the sensors on base_link; mounting.py).
    imu_mount_rpy_rad: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), "rotation of the IMU's axes in base_link, roll pitch yaw about fixed x y z (v_base = R "
        "v_imu); its samples are turned into base_link's", unit="rad", lo=-3.1416, hi=3.1416,
    )
    imu_mount_xyz_m: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), "position of the IMU in base_link: its centripetal and tangential acceleration is taken "
        "out of its samples", unit="m", lo=-5.0, hi=5.0,
    )
    gpr_antenna_xyz_m: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), "position of the GPR antenna in base_link: its speed v + omega x r is turned into the "
        "body origin's", unit="m", lo=-5.0, hi=5.0,
    )
    imu_frame: str = param(
        "", "frame_id the IMU messages should carry (the frame the mounting describes); a message with another "
        "is used, counted and warned about once; empty = not checked",
    )

    # Outputs of the node (REP-105 frames).
    odom_frame: str = param("odom", "frame of the published pose (header.frame_id of /odometry and TF)")
    base_frame: str = param("base_link", "body frame (child_frame_id of /odometry and TF)")
    publish_tf: bool = param(True, "broadcast the odom -> base_link transform on /tf after each update")
    odom_max_correction_mps: float = param(
        0.1, "the published pose (REP-105: continuous) follows the estimated motion and closes its distance to the "
        "estimate at most this fast; 0 with odom_max_correction_radps 0: publish the estimate as is "
        "(continuity.py)", unit="m/s", lo=0.0, hi=100.0,
    )
    odom_max_correction_radps: float = param(
        0.02, "the published orientation closes its angle to the estimate at most this fast", unit="rad/s",
        lo=0.0, hi=100.0,
    )
    publish_imu_rate: bool = param(
        False, "also publish the IMU-rate prediction between updates on /odometry/imu_rate"
    )
    odom_publish_before_solve: bool = param(
        True, "at an IMU-count keyframe, publish the IMU's prediction from the last solved keyframe first and solve "
        "the keyframe after it: /odometry waits for no smoother update, and the published pose takes in each "
        "solution one keyframe later (docs/DESIGN.md, section 2.11)"
    )

    # IMU model (Xsens MTi-30).
    gravity_mps2: float = param(
        9.80665, "magnitude of gravity in the odom frame", unit="m/s^2", lo=9.7, hi=9.9
    )
    imu_gyro_noise_density: float = param(
        2.28e-3, "gyroscope white-noise density", unit="rad/s/sqrt(Hz)", lo=1e-6, hi=1.0
    )
    imu_accel_noise_density: float = param(
        8.27e-3, "accelerometer white-noise density", unit="m/s^2/sqrt(Hz)", lo=1e-6, hi=10.0
    )
    imu_gyro_bias_random_walk: float = param(
        5.02e-5, "gyroscope bias random walk", unit="rad/s^2/sqrt(Hz)", lo=1e-9, hi=1.0
    )
    imu_accel_bias_random_walk: float = param(
        1.33e-4, "accelerometer bias random walk", unit="m/s^3/sqrt(Hz)", lo=1e-9, hi=10.0
    )
    imu_integration_sigma: float = param(
        1e-4, "preintegration position integration noise", unit="m/sqrt(Hz)", lo=1e-9, hi=1.0
    )
    imu_max_hold_s: float = param(
        0.05, "longest span one IMU sample is held for; beyond it the interval is an IMU gap", unit="s",
        lo=0.001, hi=1.0,
    )
    imu_gap_noise_scale: float = param(
        30.0, "factor on the IMU noise densities for an interval with an IMU gap", lo=1.0, hi=1e4
    )
    imu_max_accel_mps2: float = param(160.0, "accelerometer readings above this are rejected", unit="m/s^2",
                                      lo=1.0, hi=1e4)
    imu_max_gyro_radps: float = param(35.0, "gyroscope readings above this are rejected", unit="rad/s",
                                      lo=0.1, hi=1e3)

    # Trigger.
    keyframe_imu_samples: int = param(20, "IMU samples since the last keyframe that trigger a new one (N)",
                                      unit="samples", lo=1, hi=10000)
    keyframe_timer_interval_s: float = param(
        0.25, "time since the last keyframe (ROS clock) that triggers a new one", unit="s", lo=0.005, hi=5.0
    )
    max_keyframe_gap_s: float = param(
        2.0, "a keyframe interval longer than this resets the graph (must stay below the lag)", unit="s",
        lo=0.01, hi=60.0,
    )

    # Smoother.
    smoother_lag_s: float = param(
        8.0, "fixed-lag smoother window: older keyframes are marginalised; keep it above twice the GPR "
        "latency (docs/DESIGN.md, section 2.7)", unit="s", lo=0.1, hi=600.0,
    )
    marginalize_block_s: float = param(
        0.5, "smoother stamps are floored to blocks of this length, so keyframes leave the window a "
        "block at a time (docs/DESIGN.md, section 2.7)", unit="s", lo=0.001, hi=60.0,
    )
    factorization: str = param("QR", "iSAM2 linear factorization", choices=("QR", "CHOLESKY"))
    relinearize: bool = param(
        False, "let iSAM2 relinearize (off: every factor keeps its first linearization point; docs/DESIGN.md, "
        "section 2.7)"
    )
    # Used when relinearize is on. Given the rotations, the IMU and body-velocity factors are linear
    # in position, velocity and bias (gtsam's first-order bias correction).
    relinearize_rotation_rad: float = param(
        0.1, "iSAM2 relinearizes a pose whose rotation delta exceeds this", unit="rad", lo=0.0, hi=10.0
    )
    relinearize_translation_m: float = param(
        10.0, "iSAM2 relinearizes a pose whose translation delta exceeds this", unit="m", lo=0.0, hi=1000.0
    )
    relinearize_velocity_mps: float = param(
        1.0, "iSAM2 relinearizes a velocity whose delta exceeds this", unit="m/s", lo=0.0, hi=100.0
    )
    relinearize_bias: float = param(
        0.1, "iSAM2 relinearizes a bias whose delta exceeds this (rad/s and m/s^2)", lo=0.0, hi=100.0
    )
    wildfire_threshold: float = param(
        1e-3, "iSAM2 Gauss-Newton wildfire threshold: deltas below it stop the back-substitution", lo=0.0,
        hi=1.0,
    )
    relinearize_skip: int = param(1, "iSAM2 checks for relinearization every this many updates", lo=1, hi=100)
    compute_covariance: bool = param(True, "compute pose/twist marginal covariances after every update")

    # Wheel encoder (body velocity factor).
    wheel_forward_sigma_scale: float = param(
        1.0, "factor on the reported wheel-speed sigma for the forward component", lo=0.01, hi=1000.0
    )
    wheel_forward_sigma_min_mps: float = param(0.01, "floor of the forward wheel-speed sigma", unit="m/s",
                                               lo=1e-6, hi=10.0)
    wheel_lateral_sigma_mps: float = param(0.05, "non-holonomic sigma of the lateral body velocity",
                                           unit="m/s", lo=1e-6, hi=10.0)
    wheel_vertical_sigma_mps: float = param(0.05, "non-holonomic sigma of the vertical body velocity",
                                            unit="m/s", lo=1e-6, hi=10.0)
    wheel_scale_state: bool = param(
        False, "calibrate the wheel's speed scale s (its radius error) against the GPR speeds too, beside the IMU "
        "(wheel_scale_from_imu); the wheel factors use s x wheel speed (see wheel_scale.py). Off by default: it "
        "needs a GPR reader whose per-run scale bias is below the wheel's radius error, which the shipped "
        "GPR-OdomNet's is not (see docs/DESIGN.md, section 4.7)",
    )
    wheel_scale_prior_sigma: float = param(
        0.03, "prior sigma of the wheel scale s (mean 1): the spread of the wheel's scale error over runs "
        "(`gpr-loc calibrate scale-priors` measures it on the training split; see docs/DESIGN.md, section 4.7)",
        lo=1e-6, hi=1.0,
    )
    wheel_scale_gpr_bias_sigma: float = param(
        0.05, "prior sigma of GPR's own scale error, one for all its speeds of a run (wave speed, ground; "
        "`gpr-loc calibrate scale-priors` measures it on GPR-OdomNet's validation sequences; see docs/DESIGN.md, "
        "section 4.7): however many GPR speeds agree, s moves only prior_sigma^2 / (prior_sigma^2 + this^2) of "
        "the way to them (0.26 with the defaults); 0 = GPR's scale taken as exact", lo=0.0, hi=1.0,
    )
    wheel_scale_random_walk: float = param(
        1e-4, "random-walk density of the wheel scale s", unit="1/sqrt(s)", lo=0.0, hi=1.0
    )
    wheel_scale_min_speed_mps: float = param(
        0.1, "GPR windows where the wheel's mean speed is below this carry no scale information", unit="m/s",
        lo=0.0, hi=10.0,
    )
    wheel_scale_gate_sigmas: float = param(
        3.0, "a GPR speed further than this many sigmas from s x wheel speed does not update s (0: no gate)",
        lo=0.0, hi=1000.0,
    )
    wheel_scale_history_s: float = param(
        10.0, "wheel speeds kept to compare with late GPR windows", unit="s", lo=0.1, hi=600.0
    )
    wheel_scale_window_pad_s: float = param(
        1.6, "a GPR speed is compared with the wheel's mean speed from this long before its window's start to this "
        "long after its end: the span of traces its pair was read from (half a B-scan window, 32 traces at "
        "20 Hz; see wheel_scale.py)", unit="s", lo=0.0, hi=60.0,
    )
    wheel_scale_from_imu: bool = param(
        True, "calibrate the wheel's speed scale s against the IMU: the change of the wheel's mean speed from one "
        "wheel_scale_imu_window_s to the next against the one the forward specific force integrates to (see "
        "speed_changes.py, wheel_scale.py); the wheel factors use s x wheel speed in every mode",
    )
    wheel_scale_imu_window_s: float = param(
        1.0, "length of the windows whose mean speeds are compared, two by two", unit="s", lo=0.05, hi=60.0,
    )
    wheel_scale_imu_max_gap_s: float = param(
        0.1, "a pair of windows in which the wheel's readings or the IMU's samples are further apart than this is "
        "not used (a slip's left-out readings, a sensor that stopped)", unit="s", lo=0.001, hi=10.0,
    )
    wheel_scale_imu_bias_sigma: float = param(
        0.1, "prior sigma of the forward specific force that is no acceleration (accelerometer bias, gravity along "
        "a tilted axis), estimated with s", unit="m/s^2", lo=1e-6, hi=10.0,
    )
    wheel_scale_imu_bias_walk: float = param(
        1e-3, "random-walk density of that forward bias", unit="m/s^2/sqrt(s)", lo=0.0, hi=10.0,
    )
    wheel_slip_detection: bool = param(
        True, "leave out the wheel readings of a slip, found against the IMU (see slips.py): the wheel's change of "
        "speed over wheel_slip_window_s falls short of the IMU's integrated forward acceleration by more than "
        "wheel_slip_threshold_mps; counted as wheel_slipping on /diagnostics",
    )
    wheel_slip_retract: bool = param(
        True, "take a slip's onset back out of the graph: the readings from the start of the span that showed the "
        "slip to its detection went into wheel factors before the detector saw it; those factors are replaced in "
        "the next update by ones without them (see retraction.py); counted as wheel_retracted on /diagnostics",
    )
    wheel_slip_threshold_mps: float = param(
        0.08, "shortfall of the wheel's speed change against the IMU's that starts a slip; the slip ends when the "
        "wheel is back within half of it of the speed the IMU carried forward", unit="m/s", lo=1e-4, hi=10.0,
    )
    wheel_slip_window_s: float = param(
        0.3, "span over which the wheel's and the IMU's speed changes are compared (a slip's onset takes ~0.2 s)",
        unit="s", lo=0.02, hi=10.0,
    )
    wheel_slip_average_s: float = param(
        0.1, "each end of that span is the mean of the wheel's readings over this (a reading's noise would start "
        "false slips)", unit="s", lo=0.01, hi=10.0,
    )
    wheel_slip_max_s: float = param(
        3.5, "a slip ends at the latest this long after its span began (the IMU's integrated speed drifts)",
        unit="s", lo=0.1, hi=60.0,
    )
    wheel_slip_bias_window_s: float = param(
        10.0, "trailing mean of the forward specific force taken as its slow part (accelerometer bias, gravity "
        "along a tilted axis) and removed before integrating", unit="s", lo=0.5, hi=600.0,
    )
    stationary_gyro_bias: bool = param(
        True, "at a standstill (every wheel reading of a keyframe interval at or below still_speed_mps) the "
        "interval's mean gyro measures the gyro bias (zero angular-rate update)",
    )
    stationary_max_rate_radps: float = param(
        0.02, "no stationary update when the mean gyro differs from the current bias by more than this (turning "
        "in place)", unit="rad/s", lo=0.0, hi=10.0,
    )
    wheel_max_variance: float = param(100.0, "wheel-speed variances above this are rejected", unit="m^2/s^2",
                                      lo=1e-9, hi=1e6)
    wheel_max_speed_mps: float = param(10.0, "wheel speeds above this are rejected", unit="m/s",
                                       lo=0.1, hi=100.0)

    # GPR forward speed.
    gpr_sigma_scale: float = param(1.0, "factor on the reported GPR speed sigma", lo=0.01, hi=1000.0)
    gpr_sigma_min_mps: float = param(0.005, "floor of the GPR speed sigma", unit="m/s", lo=1e-6, hi=10.0)
    gpr_robust_kernel: str = param(
        "none", "M-estimator on the GPR factors: a GPR speed more than gpr_robust_k sigmas off pulls with a "
        "bounded (huber) or vanishing (cauchy) force", choices=ROBUST_KERNELS,
    )
    gpr_robust_k: float = param(1.345, "threshold of gpr_robust_kernel, in sigmas of the GPR speed", lo=0.01,
                                hi=100.0)
    gpr_max_variance: float = param(100.0, "GPR speed variances above this are rejected", unit="m^2/s^2",
                                    lo=1e-9, hi=1e6)
    gpr_max_speed_mps: float = param(10.0, "GPR speeds above this are rejected", unit="m/s", lo=0.1, hi=100.0)
    gpr_max_window_s: float = param(30.0, "GPR observations spanning more than this are rejected", unit="s",
                                    lo=0.01, hi=600.0)
    gpr_max_pending: int = param(200, "GPR observations waiting for their keyframe; more are dropped",
                                 lo=1, hi=100000)

    # Start-up: gravity alignment and priors.
    init_imu_samples: int = param(
        200, "IMU samples averaged for gravity alignment (and the gyro bias)", unit="samples",
        lo=1, hi=100000,
    )
    init_max_imu_samples: int = param(
        2000, "while the wheel encoder reads standstill, the start-up window grows up to this many IMU samples "
        "(a longer gyro-bias average); it closes at the first wheel motion", unit="samples", lo=1, hi=1000000,
    )
    still_speed_mps: float = param(
        0.005, "wheel speed at or below which the cart counts as standing (start-up window, stationary gyro bias)",
        unit="m/s", lo=0.0, hi=1.0,
    )
    init_static_accel_std_mps2: float = param(
        0.4, "per-axis accel std below which the start-up window counts as static", unit="m/s^2",
        lo=0.0, hi=10.0,
    )
    init_static_gyro_std_radps: float = param(
        0.1, "per-axis gyro std below which the start-up window counts as static", unit="rad/s",
        lo=0.0, hi=10.0,
    )
    init_tilt_sigma_rad: float = param(0.02, "prior sigma of roll/pitch after a static alignment", unit="rad",
                                       lo=1e-6, hi=3.0)
    init_tilt_sigma_moving_rad: float = param(0.1, "prior sigma of roll/pitch when not static", unit="rad",
                                              lo=1e-6, hi=3.0)
    init_yaw_sigma_rad: float = param(1e-3, "prior sigma of yaw (the odom frame's yaw is fixed)", unit="rad",
                                      lo=1e-6, hi=3.0)
    init_position_sigma_m: float = param(
        1e-3, "prior sigma of the first position", unit="m", lo=1e-6, hi=100.0
    )
    init_velocity_sigma_mps: float = param(0.02, "prior sigma of the first velocity when static", unit="m/s",
                                           lo=1e-6, hi=10.0)
    init_velocity_sigma_moving_mps: float = param(0.5, "prior sigma of the first velocity when not static",
                                                  unit="m/s", lo=1e-6, hi=10.0)
    init_gyro_bias_sigma_radps: float = param(
        5e-4, "static start-up: floor of the gyro-bias prior sigma, added in quadrature to the standard error of "
        "the window's mean gyro (imu_gyro_noise_density / sqrt(window)); see alignment.gyro_bias_prior_sigma",
        unit="rad/s", lo=1e-9, hi=1.0,
    )
    init_gyro_bias_sigma_moving_radps: float = param(0.05, "prior sigma of the gyro bias when not static",
                                                     unit="rad/s", lo=1e-9, hi=1.0)
    init_accel_bias_sigma_mps2: float = param(0.1, "prior sigma of the accelerometer bias", unit="m/s^2",
                                              lo=1e-9, hi=10.0)

    # Sanity limits: a state beyond them resets the graph.
    sanity_max_speed_mps: float = param(15.0, "estimated speeds above this reset the graph", unit="m/s",
                                        lo=0.1, hi=1000.0)
    sanity_max_gyro_bias_radps: float = param(0.5, "estimated gyro biases above this reset the graph",
                                              unit="rad/s", lo=1e-4, hi=100.0)
    sanity_max_accel_bias_mps2: float = param(3.0, "estimated accel biases above this reset the graph",
                                              unit="m/s^2", lo=1e-3, hi=100.0)
    clock_jump_back_s: float = param(
        1.0, "a stamp or clock going back by more than this resets the graph (bag loop); less is rejected",
        unit="s", lo=0.0, hi=3600.0,
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.init_max_imu_samples < self.init_imu_samples:
            raise ConfigError(
                f"{self.component}: init_max_imu_samples ({self.init_max_imu_samples}) must be at least "
                f"init_imu_samples ({self.init_imu_samples})"
            )
        if self.wheel_scale_history_s <= 2.0 * self.wheel_scale_window_pad_s:
            raise ConfigError(
                f"{self.component}: wheel_scale_history_s ({self.wheel_scale_history_s}) must exceed twice "
                f"wheel_scale_window_pad_s ({self.wheel_scale_window_pad_s}): the wheel speeds a GPR speed is "
                "compared with must still be there when it arrives"
            )
        if self.wheel_scale_imu_max_gap_s >= self.wheel_scale_imu_window_s:
            raise ConfigError(
                f"{self.component}: wheel_scale_imu_max_gap_s ({self.wheel_scale_imu_max_gap_s}) must be below "
                f"wheel_scale_imu_window_s ({self.wheel_scale_imu_window_s})"
            )
        if self.max_keyframe_gap_s + self.marginalize_block_s >= self.smoother_lag_s:
            raise ConfigError(
                f"{self.component}: max_keyframe_gap_s + marginalize_block_s "
                f"({self.max_keyframe_gap_s} + {self.marginalize_block_s}) must be below smoother_lag_s "
                f"({self.smoother_lag_s})"
            )
