"""The generator's parameters: what to simulate and the sensor figures, one frozen config.

The material and subsurface statistics of each site are not parameters: they belong to the
site (`gpr_sim.sites`). The sensor defaults are the CMU-GPR rig's: Noggin 500 GPR at about
20 traces/s, Xsens MTi-30 IMU at 200 Hz, a 1024-PPR wheel encoder, a Leica TS15 total station.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from bag_convert.schema import SITES
from gpr_common.config import Config, param
from gpr_common.errors import ConfigError


@dataclass(frozen=True)
class SimConfig(Config):
    """One synthetic CMU-GPR sequence: site, seed, duration and the sensor models."""

    component: ClassVar[str] = "gpr_sim"

    site: str = param("nsh_b", "site whose material and subsurface statistics are simulated", choices=SITES)
    seed: int = param(0, "seed of the layout, reflectors, trajectory and sensor noise", lo=0, hi=2**31 - 1)
    duration_s: float = param(180.0, "length of the recording", unit="s", lo=1.0, hi=7200.0)

    gpr_rate_hz: float = param(20.0, "GPR trace rate (time-triggered)", unit="Hz", lo=1.0, hi=200.0)
    gpr_jitter_s: float = param(1e-3, "GPR trigger jitter (uniform half-width)", unit="s", lo=0.0, hi=0.01)
    gpr_drop_prob: float = param(0.002, "probability that a trace is lost", lo=0.0, hi=0.5)

    imu_rate_hz: float = param(200.0, "IMU sample rate", unit="Hz", lo=50.0, hi=1000.0)
    imu_jitter_s: float = param(2e-5, "IMU stamp jitter (uniform half-width)", unit="s", lo=0.0, hi=1e-3)
    gyro_noise_density: float = param(
        2.28e-3, "gyro white noise density", unit="rad/s/sqrt(Hz)", lo=0.0, hi=1.0
    )
    accel_noise_density: float = param(
        8.27e-3, "accel white noise density", unit="m/s^2/sqrt(Hz)", lo=0.0, hi=1.0
    )
    gyro_bias_walk: float = param(5.02e-5, "gyro bias random walk", unit="rad/s/sqrt(s)", lo=0.0, hi=0.1)
    accel_bias_walk: float = param(1.33e-4, "accel bias random walk", unit="m/s^2/sqrt(s)", lo=0.0, hi=0.1)
    gyro_bias_init: float = param(1e-3, "std of the initial gyro bias per axis", unit="rad/s", lo=0.0, hi=0.1)
    accel_bias_init: float = param(
        0.03, "std of the initial accel bias per axis", unit="m/s^2", lo=0.0, hi=1.0
    )
    orient_tilt_sigma_deg: float = param(
        0.2, "roll/pitch error of the orientation output", unit="deg", lo=0.0, hi=10.0
    )
    orient_yaw_sigma_deg: float = param(
        1.0, "heading error of the orientation output", unit="deg", lo=0.0, hi=30.0
    )
    gravity_mps2: float = param(9.80665, "gravity magnitude", unit="m/s^2", lo=9.7, hi=9.9)
    imu_rotation_rpy_deg: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), "mounting of the IMU: its axes' rotation in base_link as roll, pitch, yaw (x-y-z, fixed "
        "axes); its samples are in its own axes", unit="deg", lo=-180.0, hi=180.0,
    )
    imu_lever_arm_m: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), "mounting of the IMU: its position in base_link (x forward, y left, z up); it feels the "
        "centripetal and tangential acceleration of that point", unit="m", lo=-5.0, hi=5.0,
    )
    gpr_lever_arm_m: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), "mounting of the GPR antenna: its position in base_link; the traces are taken where it "
        "is, so in a turn it travels further or less far than the body origin", unit="m", lo=-5.0, hi=5.0,
    )

    wheel_rate_hz: float = param(50.0, "wheel encoder sample rate", unit="Hz", lo=1.0, hi=1000.0)
    wheel_ppr: int = param(1024, "encoder counts per wheel revolution", lo=16, hi=100000)
    wheel_radius_m: float = param(
        0.1, "nominal wheel radius used to turn counts into metres", unit="m", lo=0.01, hi=1.0
    )
    wheel_scale_error_min: float = param(0.01, "smallest wheel-radius error of a sequence", lo=0.0, hi=0.2)
    wheel_scale_error_max: float = param(0.04, "largest wheel-radius error of a sequence", lo=0.0, hi=0.2)
    wheel_slips_per_min: float = param(1.5, "mean rate of slip episodes", unit="1/min", lo=0.0, hi=60.0)

    ts_rate_hz: float = param(5.0, "total station rate", unit="Hz", lo=0.5, hi=50.0)
    ts_sigma_m: float = param(0.002, "total station noise per axis", unit="m", lo=0.0, hi=0.1)
    ts_dropouts_per_min: float = param(
        1.0, "mean rate of dropout episodes (line of sight lost)", unit="1/min", lo=0.0, hi=60.0
    )
    ts_drop_prob: float = param(0.02, "probability that a single measurement is lost", lo=0.0, hi=0.5)
    prism_height_m: float = param(
        1.0, "prism height above the body origin (body z)", unit="m", lo=0.0, hi=3.0
    )

    speed_min_mps: float = param(0.3, "slowest cruise or turning speed", unit="m/s", lo=0.05, hi=2.0)
    speed_max_mps: float = param(1.0, "fastest cruise speed", unit="m/s", lo=0.1, hi=3.0)
    pace_min_mps: float = param(
        0.45, "mean speed the trajectory keeps up after the first stop", unit="m/s", lo=0.0, hi=2.0
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.wheel_scale_error_min > self.wheel_scale_error_max:
            raise ConfigError("gpr_sim.wheel_scale_error_min: above wheel_scale_error_max")
        if self.speed_min_mps >= self.speed_max_mps:
            raise ConfigError("gpr_sim.speed_min_mps: not below speed_max_mps")
        for name in ("imu_rotation_rpy_deg", "imu_lever_arm_m", "gpr_lever_arm_m"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(f"gpr_sim.{name}: needs 3 values, got {len(getattr(self, name))}")
