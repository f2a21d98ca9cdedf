"""The few fields the graph reads from its sensor messages, straight from the CDR bytes.

rclpy's deserialisation of a whole message costs tens of times more than reading the stamp and the used fields
with `struct`; at 5x replay that is a sizeable share of a core for the IMU stream alone (docs/DESIGN.md,
section 4.9).
"""

from __future__ import annotations

import struct

import numpy as np

from gpr_common.errors import MessageError


def _cdr_start(data: bytes, topic: str) -> tuple[str, int, int]:
    """(struct byte order, stamp [ns], offset of the first field after the header) of a CDR message."""
    if len(data) < 16 or data[1] not in (0, 1):
        raise MessageError(f"{topic}: not a CDR message ({len(data)} bytes)")
    order = "<" if data[1] == 1 else ">"
    sec, nanosec, frame_len = struct.unpack_from(order + "iII", data, 4)
    return order, sec * 1_000_000_000 + nanosec, 16 + frame_len


def frame_id_from_cdr(data: bytes, topic: str) -> str:
    """The header frame_id of a CDR message whose first field is a std_msgs/Header."""
    _, _, end = _cdr_start(data, topic)
    return data[16:end].rstrip(b"\0").decode("utf-8", errors="replace")


def stamp_from_cdr(data: bytes, topic: str) -> int:
    """The header stamp [ns] of a CDR message whose first field is a std_msgs/Header."""
    return _cdr_start(data, topic)[1]


def _align(offset: int, size: int) -> int:
    # CDR aligns a primitive to its size counted from the end of the 4-byte encapsulation header
    return 4 + ((offset - 4 + size - 1) & ~(size - 1))


def imu_from_cdr(data: bytes, topic: str = "/imu/data") -> tuple[int, np.ndarray, np.ndarray]:
    """sensor_msgs/Imu CDR bytes -> (stamp [ns], linear_acceleration (3,), angular_velocity (3,))."""
    order, t_ns, offset = _cdr_start(data, topic)
    offset = _align(offset, 8)  # orientation (4), its covariance (9), then angular_velocity
    try:
        gyro = struct.unpack_from(order + "3d", data, offset + 13 * 8)
        accel = struct.unpack_from(order + "3d", data, offset + 25 * 8)
    except struct.error:
        raise MessageError(f"{topic}: truncated message ({len(data)} bytes)") from None
    return t_ns, np.array(accel), np.array(gyro)


def wheel_from_cdr(data: bytes, topic: str = "/wheel/odometry") -> tuple[int, float, float]:
    """nav_msgs/Odometry CDR bytes -> (stamp [ns], twist.twist.linear.x, twist.covariance[0])."""
    order, t_ns, offset = _cdr_start(data, topic)
    try:
        (child_len,) = struct.unpack_from(order + "I", data, _align(offset, 4))
        offset = _align(_align(offset, 4) + 4 + child_len, 8)  # then pose (7 + 36), twist (6), cov
        v_fwd, _ = struct.unpack_from(order + "dd", data, offset + 43 * 8)
        (variance,) = struct.unpack_from(order + "d", data, offset + 49 * 8)
    except struct.error:
        raise MessageError(f"{topic}: truncated message ({len(data)} bytes)") from None
    return t_ns, v_fwd, variance
