"""Sensor fields read from CDR bytes (`gpr_common.ros.cdr`) are the numbers rclpy deserialises."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("frame_id", ["", "i", "imu", "imu_link", "a_much_longer_frame_name_9"])
def test_imu_fields_read_from_cdr_equal_the_message_serialised_by_rclpy(frame_id):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from gpr_common.ros.cdr import frame_id_from_cdr, imu_from_cdr

    rng = np.random.default_rng(len(frame_id))
    msg = Imu()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_613_063_708, 123_456_789
    msg.orientation.x, msg.orientation.w = 0.3, 0.9
    msg.orientation_covariance = rng.normal(size=9).tolist()
    msg.angular_velocity_covariance = rng.normal(size=9).tolist()
    msg.linear_acceleration_covariance = rng.normal(size=9).tolist()
    accel, gyro = rng.normal(size=3), rng.normal(size=3)
    a, w = msg.linear_acceleration, msg.angular_velocity
    a.x, a.y, a.z = accel.tolist()
    w.x, w.y, w.z = gyro.tolist()
    t_ns, accel_read, gyro_read = imu_from_cdr(serialize_message(msg))
    assert frame_id_from_cdr(serialize_message(msg), "/imu/data") == frame_id
    assert t_ns == 1_613_063_708_123_456_789
    np.testing.assert_array_equal(accel_read, accel)
    np.testing.assert_array_equal(gyro_read, gyro)


@pytest.mark.parametrize(("frame_id", "child_frame_id"), [("", ""), ("odom", "base_link"), ("o", "wheel_frame_x")])
def test_wheel_speed_and_variance_read_from_cdr_equal_the_message_serialised_by_rclpy(frame_id, child_frame_id):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from gpr_common.ros.cdr import wheel_from_cdr

    rng = np.random.default_rng(len(frame_id) + 7 * len(child_frame_id))
    msg = Odometry(child_frame_id=child_frame_id)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 42, 999_999_999
    msg.pose.covariance = rng.normal(size=36).tolist()
    msg.pose.pose.position.x = 5.0
    cov = rng.normal(size=36)
    msg.twist.covariance = cov.tolist()
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = 0.73, -1.0, 2.0
    assert wheel_from_cdr(serialize_message(msg)) == (42_999_999_999, 0.73, cov[0])


def test_truncated_or_foreign_bytes_are_one_input_error_naming_the_topic():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from gpr_common.errors import MessageError
    from gpr_common.ros.cdr import imu_from_cdr, wheel_from_cdr

    data = serialize_message(Imu())
    with pytest.raises(MessageError, match="/imu/data: truncated"):
        imu_from_cdr(data[:100])
    with pytest.raises(MessageError, match="/wheel/odometry: not a CDR message"):
        wheel_from_cdr(b"\x00\x07" + data[2:])
