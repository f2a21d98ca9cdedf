"""CMU-GPR tables -> ROS 2 messages (rosbags classes), one builder per topic.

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
density² × rate (gyro 2.28e-3 rad/s/√Hz, accel 8.27e-3 m/s²/√Hz).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from bag_convert import schema, wheel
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
class Message:
    """One serialized message, ready for a bag: topic, stamp [ns] and CDR bytes."""

    topic: str
    t_ns: int
    data: bytes


class _Builder:
    """Message classes of the gpr-loc type store, and a header/stamp helper."""

    def __init__(self) -> None:
        self.store = gpr_typestore()
        t = self.store.types
        self.Time = t["builtin_interfaces/msg/Time"]
        self.Header = t["std_msgs/msg/Header"]
        self.Vector3 = t["geometry_msgs/msg/Vector3"]
        self.Quaternion = t["geometry_msgs/msg/Quaternion"]
        self.Point = t["geometry_msgs/msg/Point"]
        self.Pose = t["geometry_msgs/msg/Pose"]
        self.Twist = t["geometry_msgs/msg/Twist"]
        self.PoseWithCovariance = t["geometry_msgs/msg/PoseWithCovariance"]
        self.TwistWithCovariance = t["geometry_msgs/msg/TwistWithCovariance"]

    def header(self, t_ns: int, frame_id: str):  # noqa: ANN201 - rosbags Header
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        return self.Header(stamp=self.Time(sec=sec, nanosec=nanosec), frame_id=frame_id)

    def serialize(self, msg: object, topic: str) -> bytes:
        return bytes(self.store.serialize_cdr(msg, MSGTYPES[topic]))


def _rate_hz(t_ns: np.ndarray) -> float:
    return 1e9 / float(np.median(np.diff(t_ns))) if t_ns.size > 1 else 200.0


def gpr_messages(table, b: _Builder | None = None) -> Iterator[Message]:
    """`/gpr/trace` for each row of a GprTable (t_ns (N,), counts (N, 201) int16)."""
    b = b or _Builder()
    GprTrace = b.store.types["gpr_msgs/msg/GprTrace"]
    interval_s = schema.SAMPLE_INTERVAL_PS * 1e-12
    factor = schema.MV_FULL_SCALE / schema.COUNTS_FULL_SCALE
    counts = np.ascontiguousarray(table.counts, dtype=np.int16)
    for t_ns, row in zip(table.t_ns.tolist(), counts, strict=True):
        msg = GprTrace(header=b.header(t_ns, GPR_FRAME), samples=row, sample_interval_s=interval_s,
                       counts_to_mv=factor)
        yield Message(TRACE_TOPIC, t_ns, b.serialize(msg, TRACE_TOPIC))


def imu_messages(table, *, use_orientation: bool = False, b: _Builder | None = None) -> Iterator[Message]:
    """`/imu/data` for each row of an ImuTable (t_ns, accel_mps2 (N,3), gyro_radps (N,3), orient_wxyz (N,4))."""
    b = b or _Builder()
    Imu = b.store.types["sensor_msgs/msg/Imu"]
    rate_hz = _rate_hz(table.t_ns)
    gyro_cov = np.diag([GYRO_NOISE_DENSITY**2 * rate_hz] * 3).ravel()
    accel_cov = np.diag([ACCEL_NOISE_DENSITY**2 * rate_hz] * 3).ravel()
    no_orientation_cov = np.zeros(9)
    no_orientation_cov[0] = -1.0
    orient_cov = np.diag([1e-3] * 3).ravel() if use_orientation else no_orientation_cov
    for t_ns, a, g, q in zip(table.t_ns.tolist(), table.accel_mps2.tolist(), table.gyro_radps.tolist(),
                             table.orient_wxyz.tolist(), strict=True):
        quat = b.Quaternion(x=q[1], y=q[2], z=q[3], w=q[0]) if use_orientation else b.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
        msg = Imu(header=b.header(t_ns, IMU_FRAME), orientation=quat, orientation_covariance=orient_cov,
                  angular_velocity=b.Vector3(x=g[0], y=g[1], z=g[2]), angular_velocity_covariance=gyro_cov,
                  linear_acceleration=b.Vector3(x=a[0], y=a[1], z=a[2]),
                  linear_acceleration_covariance=accel_cov)
        yield Message(IMU_TOPIC, t_ns, b.serialize(msg, IMU_TOPIC))


def wheel_messages(table, *, b: _Builder | None = None) -> Iterator[Message]:
    """`/wheel/odometry` for each row of a WheelTable (t_ns (N,), dist_m (N,))."""
    b = b or _Builder()
    Odometry = b.store.types["nav_msgs/msg/Odometry"]
    v_mps, var = wheel.forward_speed(table.t_ns, table.dist_m)
    pose_cov = np.diag([1e-4] + [UNKNOWN_VARIANCE] * 5).ravel()
    for t_ns, d, v, vv in zip(table.t_ns.tolist(), table.dist_m.tolist(), v_mps.tolist(), var.tolist(),
                              strict=True):
        twist_cov = np.diag([vv] + [UNKNOWN_VARIANCE] * 5).ravel()
        msg = Odometry(
            header=b.header(t_ns, ODOM_FRAME), child_frame_id=BASE_FRAME,
            pose=b.PoseWithCovariance(pose=b.Pose(position=b.Point(x=d, y=0.0, z=0.0),
                                                  orientation=b.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                      covariance=pose_cov),
            twist=b.TwistWithCovariance(twist=b.Twist(linear=b.Vector3(x=v, y=0.0, z=0.0),
                                                      angular=b.Vector3(x=0.0, y=0.0, z=0.0)),
                                        covariance=twist_cov),
        )
        yield Message(WHEEL_TOPIC, t_ns, b.serialize(msg, WHEEL_TOPIC))


def ground_truth_messages(table, *, b: _Builder | None = None) -> Iterator[Message]:
    """`/ground_truth/position` for each row of a TotalStationTable (t_ns (N,), pos_m (N,3))."""
    b = b or _Builder()
    PointStamped = b.store.types["geometry_msgs/msg/PointStamped"]
    for t_ns, p in zip(table.t_ns.tolist(), table.pos_m.tolist(), strict=True):
        msg = PointStamped(header=b.header(t_ns, GROUND_TRUTH_FRAME), point=b.Point(x=p[0], y=p[1], z=p[2]))
        yield Message(GROUND_TRUTH_TOPIC, t_ns, b.serialize(msg, GROUND_TRUTH_TOPIC))
