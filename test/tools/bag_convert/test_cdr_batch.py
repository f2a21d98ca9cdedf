"""Batch CDR serialization is byte-identical to rosbags' serialize_cdr, message by message."""

from __future__ import annotations

import numpy as np
import pytest

from bag_convert.cdr_batch import serialize_batch
from bag_convert.typestore import gpr_typestore


def one_by_one(store, msgtype: str, build) -> list[bytes]:  # noqa: ANN001
    return [bytes(store.serialize_cdr(msg, msgtype)) for msg in build]


def test_imu_batch_equals_rosbags_for_random_values():
    store = gpr_typestore()
    t = store.types
    rng = np.random.default_rng(1)
    n = 50
    sec, nsec = rng.integers(0, 2**31, n), rng.integers(0, 10**9, n)
    acc, gyro, cov = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=9)
    expected = one_by_one(
        store,
        "sensor_msgs/msg/Imu",
        (
            t["sensor_msgs/msg/Imu"](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](sec=int(sec[i]), nanosec=int(nsec[i])), frame_id="imu_link"
                ),
                orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=cov,
                angular_velocity=t["geometry_msgs/msg/Vector3"](x=gyro[i, 0], y=gyro[i, 1], z=gyro[i, 2]),
                angular_velocity_covariance=cov,
                linear_acceleration=t["geometry_msgs/msg/Vector3"](x=acc[i, 0], y=acc[i, 1], z=acc[i, 2]),
                linear_acceleration_covariance=np.zeros(9),
            )
            for i in range(n)
        ),
    )
    got = serialize_batch(
        store,
        "sensor_msgs/msg/Imu",
        n,
        {
            "header.stamp.sec": sec,
            "header.stamp.nanosec": nsec,
            "orientation.w": 1.0,
            "orientation_covariance": cov,
            "angular_velocity.x": gyro[:, 0],
            "angular_velocity.y": gyro[:, 1],
            "angular_velocity.z": gyro[:, 2],
            "angular_velocity_covariance": cov,
            "linear_acceleration.x": acc[:, 0],
            "linear_acceleration.y": acc[:, 1],
            "linear_acceleration.z": acc[:, 2],
        },
        strings={"header.frame_id": "imu_link"},
    )
    assert got == expected


@pytest.mark.parametrize("frame_id", ["", "a", "gpr_link", "abcdefg"])  # every string-padding case
def test_gpr_trace_batch_with_a_sequence_equals_rosbags(frame_id):
    store = gpr_typestore()
    t = store.types
    rng = np.random.default_rng(2)
    n, length = 7, 201
    samples = rng.integers(-32768, 32767, (n, length)).astype(np.int16)
    expected = one_by_one(
        store,
        "gpr_msgs/msg/GprTrace",
        (
            t["gpr_msgs/msg/GprTrace"](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](sec=i, nanosec=3), frame_id=frame_id
                ),
                samples=samples[i],
                sample_interval_s=2e-10,
                counts_to_mv=50 / 32767,
            )
            for i in range(n)
        ),
    )
    got = serialize_batch(
        store,
        "gpr_msgs/msg/GprTrace",
        n,
        {
            "header.stamp.sec": np.arange(n),
            "header.stamp.nanosec": 3,
            "samples": samples,
            "sample_interval_s": 2e-10,
            "counts_to_mv": 50 / 32767,
        },
        strings={"header.frame_id": frame_id},
    )
    assert got == expected


def test_odometry_with_nested_strings_and_covariances_equals_rosbags():
    store = gpr_typestore()
    t = store.types
    n = 5
    v = np.linspace(-1, 1, n)
    cov = np.diag([0.01, 1e6, 1e6, 1e6, 1e6, 1e6]).ravel()
    expected = one_by_one(
        store,
        "nav_msgs/msg/Odometry",
        (
            t["nav_msgs/msg/Odometry"](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=i), frame_id="odom"
                ),
                child_frame_id="base_link",
                pose=t["geometry_msgs/msg/PoseWithCovariance"](
                    pose=t["geometry_msgs/msg/Pose"](
                        position=t["geometry_msgs/msg/Point"](x=v[i], y=0.0, z=0.0),
                        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    ),
                    covariance=cov,
                ),
                twist=t["geometry_msgs/msg/TwistWithCovariance"](
                    twist=t["geometry_msgs/msg/Twist"](
                        linear=t["geometry_msgs/msg/Vector3"](x=v[i], y=0.0, z=0.0),
                        angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    ),
                    covariance=cov,
                ),
            )
            for i in range(n)
        ),
    )
    got = serialize_batch(
        store,
        "nav_msgs/msg/Odometry",
        n,
        {
            "header.stamp.sec": 1,
            "header.stamp.nanosec": np.arange(n),
            "pose.pose.position.x": v,
            "pose.pose.orientation.w": 1.0,
            "pose.covariance": cov,
            "twist.twist.linear.x": v,
            "twist.covariance": cov,
        },
        strings={"header.frame_id": "odom", "child_frame_id": "base_link"},
    )
    assert got == expected


def test_an_unknown_field_is_refused_by_name():
    with pytest.raises(KeyError, match="linear_acceleration.w"):
        serialize_batch(gpr_typestore(), "sensor_msgs/msg/Imu", 1, {"linear_acceleration.w": 1.0})
