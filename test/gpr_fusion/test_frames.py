"""gtsam -> ROS conversions: quaternion order, covariance reordering and rotation."""

import gtsam
import numpy as np

from gpr_fusion.alignment import align_gravity, tilt_from_specific_force
from gpr_fusion.frames import pose_cov_ros, quat_xyzw, twist_cov_ros


def test_the_quaternion_is_in_ros_order_with_non_negative_w():
    q = quat_xyzw(gtsam.Rot3.Yaw(np.pi / 2))
    np.testing.assert_allclose(q, [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    assert quat_xyzw(gtsam.Rot3.Yaw(1.5 * np.pi))[3] >= 0.0


def test_the_pose_covariance_is_reordered_to_translation_first_and_rotated_to_odom():
    # gtsam marginal [rot, trans] in the body frame: distinct variances per axis.
    cov_gtsam = np.diag([1e-4, 2e-4, 3e-4, 1.0, 4.0, 9.0])
    R = gtsam.Rot3.Yaw(np.pi / 2).matrix()  # body x points along odom y
    cov = pose_cov_ros(cov_gtsam, R)
    np.testing.assert_allclose(np.diag(cov)[:3], [4.0, 1.0, 9.0], atol=1e-12)  # x y z in odom
    np.testing.assert_allclose(np.diag(cov)[3:], [1e-4, 2e-4, 3e-4], atol=1e-15)  # roll pitch yaw


def test_the_rotation_translation_cross_terms_follow_the_blocks():
    cov_gtsam = np.eye(6)
    cov_gtsam[0, 3] = cov_gtsam[3, 0] = 0.5  # roll with body-x translation
    cov = pose_cov_ros(cov_gtsam, np.eye(3))
    assert cov[0, 3] == 0.5 and cov[3, 0] == 0.5


def test_the_twist_covariance_maps_odom_velocity_to_the_body_frame():
    R = gtsam.Rot3.Yaw(np.pi / 2).matrix()
    cov_rot_v = np.zeros((6, 6))
    cov_rot_v[3:, 3:] = np.diag([1.0, 4.0, 9.0])  # odom velocity only
    cov = twist_cov_ros(cov_rot_v, np.eye(3) * 1e-6, R, np.zeros(3))
    np.testing.assert_allclose(np.diag(cov), [4.0, 1.0, 9.0, 1e-6, 1e-6, 1e-6], atol=1e-12)
    np.testing.assert_allclose(cov, cov.T)


def test_a_yaw_uncertainty_makes_the_lateral_body_velocity_uncertain():
    cov_rot_v = np.zeros((6, 6))
    cov_rot_v[2, 2] = 0.01  # yaw
    cov = twist_cov_ros(cov_rot_v, np.zeros((3, 3)), np.eye(3), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(cov[1, 1], 0.01)  # v_y = -yaw error * v_x
    assert cov[0, 0] == 0.0


def test_gravity_alignment_recovers_roll_and_pitch_and_a_static_gyro_bias():
    R_true = gtsam.Rot3.Ypr(0.0, 0.1, -0.2)
    f_body = R_true.matrix().T @ np.array([0.0, 0.0, 9.81])
    roll, pitch = tilt_from_specific_force(f_body)
    np.testing.assert_allclose([roll, pitch], [-0.2, 0.1], atol=1e-12)
    rng = np.random.default_rng(0)
    accel = f_body + rng.normal(0.0, 0.01, (200, 3))
    gyro = np.array([0.01, -0.02, 0.003]) + rng.normal(0.0, 0.001, (200, 3))
    al = align_gravity(accel, gyro, static_accel_std_mps2=0.1, static_gyro_std_radps=0.01, yaw_rad=0.5)
    assert al.static
    np.testing.assert_allclose(al.gyro_bias_radps, [0.01, -0.02, 0.003], atol=5e-4)
    np.testing.assert_allclose(al.R_odom_body.ypr(), [0.5, 0.1, -0.2], atol=5e-3)


def test_a_moving_start_is_not_taken_for_a_gyro_bias():
    rng = np.random.default_rng(1)
    gyro = rng.normal(0.0, 0.3, (100, 3))
    al = align_gravity(np.tile([0.0, 0.0, 9.81], (100, 1)), gyro, static_accel_std_mps2=0.1,
                       static_gyro_std_radps=0.01)
    assert not al.static
    np.testing.assert_array_equal(al.gyro_bias_radps, np.zeros(3))
