"""gpr_fusion node: /imu/data + /wheel/odometry + /gpr/velocity -> /odometry, TF, /diagnostics.

A thin adapter around `FusionEstimator`: messages become (stamp, arrays) calls, every keyframe
update becomes one nav_msgs/Odometry (frame `odom`, child `base_link`, covariances from the
smoother's marginals) and, with `publish_tf`, one odom -> base_link transform. A timer on the
ROS clock (so it follows /clock in replay) drives the estimator's keyframe timer. Whatever the
estimator rejects is counted by reason and published on /diagnostics.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from gpr_common.ros.convert import ns_to_stamp, stamp_to_ns
from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS, SENSOR_QOS
from gpr_common.ros.runner import run_node
from gpr_fusion.config import FusionConfig
from gpr_fusion.errors import FusionError
from gpr_fusion.graph import FusionEstimator
from gpr_fusion.state import Estimate, Update

IMU_TOPIC = "/imu/data"
WHEEL_TOPIC = "/wheel/odometry"
GPR_TOPIC = "/gpr/velocity"
ODOM_TOPIC = "/odometry"
IMU_RATE_TOPIC = "/odometry/imu_rate"
TIMER_CHECK_S = 0.02  # how often the keyframe timer is looked at (ROS time)


class FusionNode(GprNode[FusionConfig]):
    def __init__(self) -> None:
        super().__init__("gpr_fusion", FusionConfig)
        self.core = FusionEstimator(self.config)
        self.last_published_ns = -1
        self.odom_pub = self.create_publisher(Odometry, ODOM_TOPIC, RELIABLE_QOS)
        self.imu_rate_pub = (self.create_publisher(Odometry, IMU_RATE_TOPIC, RELIABLE_QOS)
                             if self.config.publish_imu_rate else None)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", RELIABLE_QOS) if self.config.publish_tf else None
        self.create_subscription(Imu, IMU_TOPIC, self.on_imu, SENSOR_QOS)
        self.create_subscription(Odometry, WHEEL_TOPIC, self.on_wheel, SENSOR_QOS)
        self.create_subscription(TwistWithCovarianceStamped, GPR_TOPIC, self.on_gpr, LINK_QOS)
        self.create_timer(TIMER_CHECK_S, self.on_timer)

    # ------------------------------------------------------------------ inputs

    def on_imu(self, msg: Imu) -> None:
        self.counters.receive(IMU_TOPIC)
        a, w = msg.linear_acceleration, msg.angular_velocity
        update = self._call(IMU_TOPIC, self.core.add_imu, stamp_to_ns(msg.header.stamp),
                            np.array([a.x, a.y, a.z]), np.array([w.x, w.y, w.z]))
        self.publish(update)
        if update is None and self.imu_rate_pub is not None:
            estimate = self.core.propagated()
            if estimate is not None:
                self.imu_rate_pub.publish(self.odometry(estimate))

    def on_wheel(self, msg: Odometry) -> None:
        self.counters.receive(WHEEL_TOPIC)
        self._call(WHEEL_TOPIC, self.core.add_wheel, stamp_to_ns(msg.header.stamp), msg.twist.twist.linear.x,
                   msg.twist.covariance[0])

    def on_gpr(self, msg: TwistWithCovarianceStamped) -> None:
        """A speed over the window pair, stamped at its midpoint (the message carries no window)."""
        self.counters.receive(GPR_TOPIC)
        t_mid_ns = stamp_to_ns(msg.header.stamp)
        self._call(GPR_TOPIC, self.core.add_gpr, t_mid_ns, t_mid_ns, msg.twist.twist.linear.x,
                   msg.twist.covariance[0])

    def on_timer(self) -> None:
        self.publish(self._call("timer", self.core.tick, self.get_clock().now().nanoseconds))

    def _call(self, topic: str, method, *args):  # noqa: ANN001, ANN202 - a core input method and its result
        before = self.core.counters
        try:
            result = method(*args)
        except FusionError as exc:
            self.drop(topic, str(exc))
            return None
        rejected = {k: v - before.get(k, 0) for k, v in self.core.counters.items()
                    if "rejected" in k or k.endswith("_late")}
        for name, n in rejected.items():
            if n > 0:
                self.drop(topic, name)
        if topic != "timer" and not any(n > 0 for n in rejected.values()):
            self.counters.accept(topic)
        return result

    # ----------------------------------------------------------------- outputs

    def publish(self, update: Update | None) -> None:
        if update is None:
            return
        estimate = update.estimate
        if estimate.t_ns <= self.last_published_ns:
            self.counters.drop(ODOM_TOPIC, "stamp not increasing")
            return
        self.last_published_ns = estimate.t_ns
        self.odom_pub.publish(self.odometry(estimate))
        self.counters.publish(ODOM_TOPIC)
        if self.tf_pub is not None:
            self.tf_pub.publish(TFMessage(transforms=[self.transform(estimate)]))
        stats = update.stats
        self.set_diagnostic("update time [ms]", f"{stats.update_time_ms:.2f}")
        self.set_diagnostic("factors added (last update)", stats.factors_added)
        self.set_diagnostic("keyframes in window", stats.window_keyframes)
        for name, value in sorted(self.core.counters.items()):
            self.set_diagnostic(name, value)
        resets = self.core.resets
        self.set_diagnostic("resets", len(resets))
        if resets:
            self.set_diagnostic("last reset", resets[-1].reason)

    def header(self, t_ns: int) -> Header:
        return Header(stamp=ns_to_stamp(t_ns), frame_id=self.config.odom_frame)

    def odometry(self, e: Estimate) -> Odometry:
        msg = Odometry(header=self.header(e.t_ns), child_frame_id=self.config.base_frame)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in e.p_odom_m)
        q.x, q.y, q.z, q.w = (float(v) for v in e.quat_xyzw)
        msg.pose.covariance = [float(v) for v in e.pose_cov_ros.ravel()]
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        lin.x, lin.y, lin.z = (float(v) for v in e.v_body_mps)
        ang.x, ang.y, ang.z = (float(v) for v in e.omega_body_radps)
        msg.twist.covariance = [float(v) for v in e.twist_cov_ros.ravel()]
        return msg

    def transform(self, e: Estimate) -> TransformStamped:
        tf = TransformStamped(header=self.header(e.t_ns), child_frame_id=self.config.base_frame)
        t, r = tf.transform.translation, tf.transform.rotation
        t.x, t.y, t.z = (float(v) for v in e.p_odom_m)
        r.x, r.y, r.z, r.w = (float(v) for v in e.quat_xyzw)
        return tf


def main() -> None:
    raise SystemExit(run_node(FusionNode))


if __name__ == "__main__":
    main()
