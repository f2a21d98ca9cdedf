"""Sensor mounting: the IMU's samples and the GPR antenna's speed turned into base_link's, against the
generator's mounted IMU and the rigid-body velocity of an offset point."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_fusion.errors import FusionError
from gpr_fusion.mounting import Mounting, rotation_from_rpy

S = 1_000_000_000


def test_rpy_is_roll_then_pitch_then_yaw_about_fixed_axes():
    from scipy.spatial.transform import Rotation

    rpy = (0.3, -0.2, 1.9)
    np.testing.assert_allclose(rotation_from_rpy(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-12)


def test_the_generators_mounted_imu_is_turned_back_into_the_body_origins_samples():
    from gpr_sim import SimConfig
    from gpr_sim.sensors import mount_imu

    t = np.arange(0.0, 4.0, 0.005)
    yaw_rate = 0.4 * np.sin(1.5 * t)  # turning both ways, the rate changing all the time
    speed = 0.8
    f_body = np.stack([0.1 * np.cos(t), speed * yaw_rate, np.full(t.size, 9.80665)], axis=1)
    omega_body = np.stack([np.zeros(t.size), np.zeros(t.size), yaw_rate], axis=1)
    cfg = SimConfig(imu_rotation_rpy_deg=(180.0, 5.0, 90.0), imu_lever_arm_m=(0.4, 0.25, 0.3))
    f_imu, omega_imu, _ = mount_imu(f_body, omega_body, t, cfg)
    assert np.abs(f_imu - f_body).max() > 5.0  # upside down: gravity reads on -z
    mount = Mounting(tuple(np.radians(cfg.imu_rotation_rpy_deg)), cfg.imu_lever_arm_m)
    out = [mount.imu_to_body(int(round(ti * S)), f, w) for ti, f, w in zip(t, f_imu, omega_imu, strict=True)]
    f_back = np.array([o[0] for o in out])
    w_back = np.array([o[1] for o in out])
    np.testing.assert_allclose(w_back, omega_body, atol=1e-12)
    # the tangential term's rate derivative is a 50 ms backward difference, 25 ms late: here at most 0.01 m/s^2,
    # a tenth of the MTi-30's accelerometer noise per 200 Hz sample (0.12 m/s^2)
    np.testing.assert_allclose(f_back[20:], f_body[20:], atol=1.2e-2)


def test_without_a_mounting_the_samples_pass_unchanged():
    mount = Mounting()
    a, w = np.array([0.1, 0.2, 9.8]), np.array([0.0, 0.01, 0.3])
    got = mount.imu_to_body(5, a, w)
    assert got[0] is a and got[1] is w
    assert mount.gpr_to_body(0, 10, 0.7) == 0.7


def test_an_offset_antenna_in_a_turn_reads_the_rigid_body_speed_of_its_point_and_that_is_undone():
    r = np.array([0.1, 0.35, 0.2])
    mount = Mounting(gpr_xyz_m=tuple(r))
    omega = np.array([0.0, 0.0, 0.5])
    for k in range(200):  # 1 s of IMU at 200 Hz, turning left at 0.5 rad/s
        mount.imu_to_body(k * 5_000_000, np.array([0.0, 0.4, 9.81]), omega)
    v_body = np.array([0.8, 0.0, 0.0])
    v_antenna = (v_body + np.cross(omega, r))[0]  # 0.8 - 0.5 * 0.35: the inner side of the turn is slower
    assert v_antenna == pytest.approx(0.625)
    assert mount.gpr_to_body(200_000_000, 800_000_000, v_antenna) == pytest.approx(0.8)


def test_a_mounting_needs_three_finite_numbers_each():
    with pytest.raises(FusionError, match="imu_xyz_m"):
        Mounting(imu_xyz_m=(0.0, 1.0))
    with pytest.raises(FusionError, match="gpr_xyz_m"):
        Mounting(gpr_xyz_m=(0.0, float("nan"), 0.0))


@pytest.mark.slow
def test_a_rotated_offset_imu_gives_the_aligned_ate_with_its_mounting_set_and_a_clearly_worse_one_without(tmp_path):
    from gpr_eval.pipeline import ModelPaths, PipelineConfig, evaluate_prepared, prepare_sequence
    from gpr_fusion import FusionConfig
    from gpr_sim import SimConfig, simulate_to

    base = {"site": "nsh_h", "seed": 21, "duration_s": 60.0}
    # pitched up 60 deg: read as base_link's, "forward" would point into the ground. (A turn about the vertical or
    # an upside-down IMU alone is absorbed: the whole track turns with it, and Table II's alignment takes that out.)
    rpy_deg, xyz_m = (20.0, 60.0, 90.0), (0.4, 0.25, 0.3)
    aligned = simulate_to(tmp_path / "aligned", SimConfig(**base))
    mounted = simulate_to(tmp_path / "mounted", SimConfig(**base, imu_rotation_rpy_deg=rpy_deg, imu_lever_arm_m=xyz_m))
    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)

    def ate(folder, fusion: FusionConfig) -> float:  # noqa: ANN001
        cfg = PipelineConfig(fusion=fusion)
        return evaluate_prepared(prepare_sequence(folder, cfg, bare), cfg, modes=("imu_we",)).modes["imu_we"].ate.ate_m

    # The mounting on its own, the wheel taken as read: the wheel-scale calibration against the IMU integrates the
    # forward force, whose lever-arm term (angular acceleration x arm) comes from differentiated gyro readings
    # and is noisier than its noise model says, so it gains less with this IMU than with the aligned one.
    graph = FusionConfig(wheel_scale_from_imu=False)
    mounting = {"imu_mount_rpy_rad": tuple(np.radians(rpy_deg)), "imu_mount_xyz_m": xyz_m}
    reference = ate(aligned, graph)
    told = ate(mounted, graph.replace(**mounting))
    not_told = ate(mounted, graph)
    assert told == pytest.approx(reference, rel=0.1), (reference, told, not_told)  # measured 0.144 against 0.135 m
    assert not (not_told < 1.5 * reference), (reference, told, not_told)  # 0.256 m; NaN (no trajectory) is worse
    calibrated = ate(mounted, FusionConfig(**mounting))
    assert calibrated < told, (told, calibrated)  # measured 0.068 m
