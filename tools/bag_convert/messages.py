"""CMU-GPR tables -> serialized ROS 2 messages, one batch per topic.

Topics, types and frames (REP-103/105/145):

=========================  ===============================  ==========================================
topic                      type                             content
=========================  ===============================  ==========================================
``/gpr/trace``             ``gpr_msgs/msg/GprTrace``        raw int16 counts, 0.2 ns, mV factor; frame
                                                            ``gpr_link``
``/imu/data``              ``sensor_msgs/msg/Imu``          specific force and rate in ``imu_link``;
                                                            covariances from the Xsens densities;
                                                            orientation not provided (cov[0] = -1)
                                                            unless asked for
``/wheel/odometry``        ``nav_msgs/msg/Odometry``        ``odom`` -> ``base_link``; forward speed in
                                                            twist.linear.x (`bag_convert.wheel`),
                                                            pose.position.x = distance travelled
``/ground_truth/position`` ``geometry_msgs/msg/PointStamped``  prism position, frame ``total_station``
=========================  ===============================  ==========================================

The IMU covariances are the discrete-time variances of the white noise at the log's rate:
density² × rate (gyro 2.28e-3 rad/s/√Hz, accel 8.27e-3 m/s²/√Hz). Every topic is one fixed-layout
run, serialized at once by `bag_convert.cdr_batch`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bag_convert import schema, wheel
from bag_convert.cdr_batch import serialize_batch
from bag_convert.typestore import gpr_typestore

TRACE_TOPIC = "/gpr/trace"
IMU_TOPIC = "/imu/data"
WHEEL_TOPIC = "/wheel/odometry"
GROUND_TRUTH_TOPIC = "/ground_truth/position"

GPR_FRAME = "gpr_link"
IMU_FRAME = "imu_link"
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
GROUND_TRUTH_FRAME = "total_station"

GYRO_NOISE_DENSITY = 2.28e-3  # rad/s/sqrt(Hz), Xsens MTi-30
ACCEL_NOISE_DENSITY = 8.27e-3  # m/s^2/sqrt(Hz)
UNKNOWN_VARIANCE = 1e6  # for the pose of wheel odometry, which only knows the distance along the track

MSGTYPES = {
    TRACE_TOPIC: "gpr_msgs/msg/GprTrace",
    IMU_TOPIC: "sensor_msgs/msg/Imu",
    WHEEL_TOPIC: "nav_msgs/msg/Odometry",
    GROUND_TRUTH_TOPIC: "geometry_msgs/msg/PointStamped",
}


@dataclass(frozen=True)
class TopicBatch:
    """All messages of one topic: stamps t_ns (N,) int64 and their CDR bytes (N,)."""

    topic: str
    t_ns: np.ndarray
    data: list[bytes]


def _stamps(t_ns: np.ndarray) -> dict[str, np.ndarray]:
    sec, nanosec = np.divmod(np.asarray(t_ns, dtype=np.int64), 1_000_000_000)
    return {"header.stamp.sec": sec, "header.stamp.nanosec": nanosec}


def _batch(topic: str, t_ns: np.ndarray, values: dict, strings: dict[str, str]) -> TopicBatch:
    t_ns = np.asarray(t_ns, dtype=np.int64)
    data = serialize_batch(gpr_typestore(), MSGTYPES[topic], len(t_ns), {**_stamps(t_ns), **values},
                           strings=strings)
    return TopicBatch(topic, t_ns, data)


def _rate_hz(t_ns: np.ndarray) -> float:
    return 1e9 / float(np.median(np.diff(t_ns))) if t_ns.size > 1 else 200.0


def gpr_batch(table) -> TopicBatch:  # noqa: ANN001 - bag_convert.tables.GprTable
    """`/gpr/trace` for each row of a GprTable (t_ns (N,), counts (N, 201) int16)."""
    return _batch(TRACE_TOPIC, table.t_ns, {
        "samples": np.asarray(table.counts, dtype=np.int16),
        "sample_interval_s": schema.SAMPLE_INTERVAL_PS * 1e-12,
        "counts_to_mv": schema.MV_FULL_SCALE / schema.COUNTS_FULL_SCALE,
    }, {"header.frame_id": GPR_FRAME})


def imu_batch(table, *, use_orientation: bool = False) -> TopicBatch:  # noqa: ANN001 - ImuTable
    """`/imu/data` for each row of an ImuTable (t_ns, accel_mps2 (N,3), gyro_radps (N,3), orient_wxyz (N,4))."""
    rate_hz = _rate_hz(np.asarray(table.t_ns))
    values = {
        "angular_velocity_covariance": np.diag([GYRO_NOISE_DENSITY**2 * rate_hz] * 3).ravel(),
        "linear_acceleration_covariance": np.diag([ACCEL_NOISE_DENSITY**2 * rate_hz] * 3).ravel(),
    }
    for i, axis in enumerate("xyz"):
        values[f"angular_velocity.{axis}"] = table.gyro_radps[:, i]
        values[f"linear_acceleration.{axis}"] = table.accel_mps2[:, i]
    if use_orientation:
        for i, axis in enumerate("wxyz"):
            values[f"orientation.{axis}"] = table.orient_wxyz[:, i]
        values["orientation_covariance"] = np.diag([1e-3] * 3).ravel()
    else:  # REP-145: no orientation estimate
        values["orientation.w"] = 1.0
        values["orientation_covariance"] = np.array([-1.0] + [0.0] * 8)
    return _batch(IMU_TOPIC, table.t_ns, values, {"header.frame_id": IMU_FRAME})


def wheel_batch(table) -> TopicBatch:  # noqa: ANN001 - WheelTable
    """`/wheel/odometry` for each row of a WheelTable (t_ns (N,), dist_m (N,))."""
    v_mps, var = wheel.forward_speed(table.t_ns, table.dist_m)
    n = len(v_mps)
    twist_cov = np.tile(np.diag([0.0] + [UNKNOWN_VARIANCE] * 5).ravel(), (n, 1))
    twist_cov[:, 0] = var
    return _batch(WHEEL_TOPIC, table.t_ns, {
        "pose.pose.position.x": table.dist_m,
        "pose.pose.orientation.w": 1.0,
        "pose.covariance": np.diag([1e-4] + [UNKNOWN_VARIANCE] * 5).ravel(),
        "twist.twist.linear.x": v_mps,
        "twist.covariance": twist_cov,
    }, {"header.frame_id": ODOM_FRAME, "child_frame_id": BASE_FRAME})


def ground_truth_batch(table) -> TopicBatch:  # noqa: ANN001 - TotalStationTable
    """`/ground_truth/position` for each row of a TotalStationTable (t_ns (N,), pos_m (N,3))."""
    return _batch(GROUND_TRUTH_TOPIC, table.t_ns, {f"point.{axis}": table.pos_m[:, i] for i, axis in enumerate("xyz")},
                  {"header.frame_id": GROUND_TRUTH_FRAME})
