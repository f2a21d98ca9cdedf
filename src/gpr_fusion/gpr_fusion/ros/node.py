"""gpr_fusion node: /imu/data + /wheel/odometry + /gpr/velocity -> /odometry, TF, /diagnostics.

A thin adapter around `FusionEstimator`: messages become (stamp, arrays) calls, every keyframe
update becomes one nav_msgs/Odometry (frame `odom`, child `base_link`, covariances from the
smoother's marginals) and, with `publish_tf`, one odom -> base_link transform. A timer on the
ROS clock (so it follows /clock in replay) drives the estimator's keyframe timer. Whatever the
estimator rejects is counted by reason and published on /diagnostics, and so is a message the
node drops before the estimator sees it: a stamp unset (0) or far ahead of the node's clock
(``stamp_unset``, ``stamp_future``: `gpr_common.stamps`), which the estimator would take for a
clock that jumped.

Sensor input is polled (`gpr_common.ros.polling`): the /imu/data and /wheel/odometry subscriptions sit in callback
groups the executor does not wait on, and a steady timer (every `INPUT_POLL_S` of wall time) takes every message
waiting on either and feeds them to the estimator merged by clock era and stamp (each stream in its own arrival
order; `_era`): woken per message (1000 IMU messages a second at 5x replay) the node fell seconds behind on a loaded
machine (docs/DESIGN.md, section 4.9). The keyframe timer takes the waiting messages too before it looks at the
clock, so a timer keyframe is made only when no IMU message is waiting: otherwise, with the node behind, the /clock
subscription (depth 1, always the newest time) ran ahead of the queued IMU, the timer made keyframes at /clock and
the queued samples became `imu_late`.

The poll alone would make every keyframe wait up to `INPUT_POLL_S` for its last IMU sample. So once the keyframe is
at most one sample more away than the last poll took (two at 1x: a poll that comes just after two samples takes
both), and at most `ARM_MAX_SAMPLES`, the IMU subscription's group is armed (`PolledGroup.armed`): the executor
wakes on each of those samples and the one that completes the keyframe is handled on arrival. The group is disarmed
after the keyframe, so the node is woken per message for at most that many samples a keyframe: armed for the last
ten of twenty at 10x replay, the wake-ups made the node fall behind (docs/DESIGN.md, section 4.9). What that sample
makes is published before the keyframe's update runs (`odom_publish_before_solve`): the IMU's prediction from the
last solved keyframe, so /odometry waits for no smoother update; the update follows at once.

Both sensor subscriptions are raw: the node reads the few fields it uses (stamp, specific force,
rate; stamp, forward speed, its variance) straight from the CDR bytes (`gpr_common.ros.cdr`).
"""

from __future__ import annotations

import heapq

import numpy as np
from geometry_msgs.msg import TransformStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from gpr_common.errors import MessageError
from gpr_common.ros.cdr import frame_id_from_cdr, imu_from_cdr, wheel_from_cdr
from gpr_common.ros.convert import ns_to_stamp, stamp_to_ns
from gpr_common.ros.node import GprNode
from gpr_common.ros.polling import PolledGroup, take_waiting
from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS, SENSOR_QOS
from gpr_common.ros.runner import run_node
from gpr_fusion.config import FusionConfig
from gpr_fusion.errors import FusionError
from gpr_fusion.graph import FusionEstimator
from gpr_fusion.inputs import COUNTER_NAMES
from gpr_fusion.state import Estimate, Update

IMU_TOPIC = "/imu/data"
WHEEL_TOPIC = "/wheel/odometry"
GPR_TOPIC = "/gpr/velocity"
ODOM_TOPIC = "/odometry"
IMU_RATE_TOPIC = "/odometry/imu_rate"
TIMER_CHECK_S = 0.05  # how often the keyframe timer is looked at (ROS time)
INPUT_POLL_S = 0.005  # wall time between two looks at the sensor subscriptions
ARM_MAX_SAMPLES = 2  # the IMU group is armed for at most this many samples before a keyframe
_WHEEL, _IMU = 0, 1  # at equal stamps a wheel sample goes first (it belongs to the keyframe the IMU sample makes)


def _rejections(stream: str) -> tuple[str, ...]:
    """The estimator counters that mean one input of `stream` was not used."""
    return tuple(k for k in COUNTER_NAMES if k.startswith(f"{stream}_") and ("rejected" in k or k == f"{stream}_late"))


SOLVE = "solve"  # `_call`'s name for the estimator's deferred keyframe update (not an input)
_REJECTIONS = {IMU_TOPIC: _rejections("imu"), WHEEL_TOPIC: _rejections("wheel"), GPR_TOPIC: _rejections("gpr"),
               "timer": (), SOLVE: ()}


#: The sensor subscriptions: SENSOR_QOS with 30 s of IMU at 200 Hz (6 s of wall time at 5x): a node
#: starved of CPU for a while by other load on the machine catches up instead of losing samples.
INPUT_QOS = QoSProfile(depth=6000, history=SENSOR_QOS.history, reliability=SENSOR_QOS.reliability)


class FusionNode(GprNode[FusionConfig]):
    watched_rates = ("imu_expected_rate_hz", "wheel_expected_rate_hz", "gpr_expected_rate_hz")

    def __init__(self) -> None:
        super().__init__("gpr_fusion", FusionConfig)
        self.core = FusionEstimator(self.config)
        self.last_published_ns = -1
        self.jump_back_ns = int(round(self.config.clock_jump_back_s * 1e9))
        self.odom_pub = self.create_publisher(Odometry, ODOM_TOPIC, RELIABLE_QOS)
        self.imu_rate_pub = (self.create_publisher(Odometry, IMU_RATE_TOPIC, RELIABLE_QOS)
                             if self.config.publish_imu_rate else None)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", RELIABLE_QOS) if self.config.publish_tf else None
        self.stream_eras = {IMU_TOPIC: [0, None], WHEEL_TOPIC: [0, None]}  # per stream: era, last stamp (`_era`)
        self.imu_group = PolledGroup()  # armed while the keyframe is near (see the module docstring)
        self.imu_per_poll = 1
        self.imu_sub = self.create_subscription(Imu, IMU_TOPIC, self.on_imu, INPUT_QOS, raw=True,
                                                callback_group=self.imu_group)
        self.wheel_sub = self.create_subscription(Odometry, WHEEL_TOPIC, self.on_wheel, INPUT_QOS, raw=True,
                                                  callback_group=PolledGroup())
        self.create_timer(INPUT_POLL_S, self.poll_sensors, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.subscribe(TwistWithCovarianceStamped, GPR_TOPIC, self.on_gpr, LINK_QOS)
        self.watch(IMU_TOPIC, "imu_expected_rate_hz", 200.0)
        self.watch(WHEEL_TOPIC, "wheel_expected_rate_hz", 50.0)
        self.watch(GPR_TOPIC, "gpr_expected_rate_hz", 0.0)  # intermittent: only the salient pairs' speeds come
        self.last_position_sigma_m: np.ndarray | None = None
        self.imu_frame_mismatches = 0
        self.create_timer(TIMER_CHECK_S, self.on_timer)

    # ------------------------------------------------------------------ inputs

    def on_imu(self, data: bytes) -> None:
        """One message the executor took while the IMU group is armed (otherwise the subscription is polled)."""
        self.take_sensors(imu=[data])

    def poll_sensors(self) -> None:
        """The steady poll: every waiting message; how many IMU samples it found sets the arming distance."""
        self.imu_per_poll = max(1, self.take_sensors())

    def on_wheel(self, data: bytes) -> None:
        """(Not called by the executor: the subscription is polled.) One message, as if taken."""
        self.take_sensors(wheel=[data])

    def take_sensors(self, *, imu: list[bytes] | None = None, wheel: list[bytes] | None = None) -> int:
        """Feed `imu`, `wheel` (CDR) and every message waiting on their subscriptions to the estimator, by clock era
        and stamp; arm the IMU group when the keyframe is near. Returns the number of IMU messages taken."""
        imu, wheel = imu or [], wheel or []
        take_waiting(self.imu_sub, imu)
        take_waiting(self.wheel_sub, wheel)
        if self.config.imu_frame:
            self._check_imu_frames(imu)
        streams = (self._decode(IMU_TOPIC, imu_from_cdr, imu, _IMU), self._decode(WHEEL_TOPIC, wheel_from_cdr, wheel,
                                                                                  _WHEEL))
        for _, t_ns, kind, fields in heapq.merge(*streams, key=lambda item: item[:3]):
            if kind == _IMU:
                update = self._call(IMU_TOPIC, self.core.add_imu, t_ns, *fields)
                self.publish(update)
                if update is not None and update.pending:  # the keyframe's estimate is out: now its update
                    self._call(SOLVE, self.core.solve_pending)
                if update is None and self.imu_rate_pub is not None:
                    estimate = self.core.propagated()
                    if estimate is not None:
                        self.imu_rate_pub.publish(self.odometry(estimate))
            else:
                self._call(WHEEL_TOPIC, self.core.add_wheel, t_ns, *fields)
        left = self.core.imu_samples_to_keyframe
        self.imu_group.armed = left is not None and left <= min(self.imu_per_poll + 1, ARM_MAX_SAMPLES)
        return len(imu)

    def _check_imu_frames(self, messages: list[bytes]) -> None:
        """Count the IMU messages whose frame_id is not `imu_frame` (they are still used: the mounting parameters
        say how the IMU sits); the first one is warned about."""
        for data in messages:
            try:
                frame = frame_id_from_cdr(data, IMU_TOPIC)
            except MessageError:
                continue  # _decode counts it
            if frame != self.config.imu_frame:
                self.imu_frame_mismatches += 1
                if self.imu_frame_mismatches == 1:
                    self.get_logger().warning(
                        f"{IMU_TOPIC}: frame_id {frame!r}, expected {self.config.imu_frame!r} (imu_frame): the "
                        "samples are used with the imu_mount_* parameters; check that they describe this IMU")
        if self.imu_frame_mismatches:
            self.set_diagnostic("imu frame_id mismatches", self.imu_frame_mismatches)

    def _decode(self, topic: str, decode, messages: list[bytes], kind: int) -> list[tuple]:  # noqa: ANN001
        """(era, stamp, kind, fields) of each message that `decode` reads (`_era`); the others are counted as
        dropped."""
        out = []
        for data in messages:
            self.counters.receive(topic)
            try:
                t_ns, *fields = decode(data)
            except MessageError as exc:
                self.drop(topic, f"gpr_fusion: {exc}")
                continue
            if self._bad_stamp(topic, t_ns):
                continue
            out.append((self._era(topic, t_ns), t_ns, kind, fields))
        return out

    def _era(self, topic: str, t_ns: int) -> int:
        """The clock era of a sensor stream's message: it moves on when the stream's stamps jump back by more than
        `clock_jump_back_s` (a bag loop), to at least the other stream's era. Merged by (era, stamp), a batch that
        holds both sides of a loop feeds the old pass first; by stamp alone, a new-pass wheel sample went in
        before old-pass IMU samples and the estimator reset twice."""
        state = self.stream_eras[topic]
        if state[1] is not None and t_ns < state[1] - self.jump_back_ns:
            state[0] = max(state[0] + 1, *(era for era, _ in self.stream_eras.values()))
        state[1] = t_ns
        return state[0]

    def on_gpr(self, msg: TwistWithCovarianceStamped) -> None:
        """A speed over the window pair, stamped at its midpoint (the message carries no window)."""
        self.counters.receive(GPR_TOPIC)
        t_mid_ns = stamp_to_ns(msg.header.stamp)
        if t_mid_ns > self.get_clock().now().nanoseconds + self.jump_back_ns:
            # GPR comes seconds behind the IMU: after a bag loop, the last velocities of the previous
            # pass arrive once the graph has restarted; taken, they would restart it again.
            self.drop(GPR_TOPIC, "stamp ahead of the clock (from before a clock jump)")
            return
        if self._bad_stamp(GPR_TOPIC, t_mid_ns):
            return
        self._call(GPR_TOPIC, self.core.add_gpr, t_mid_ns, t_mid_ns, msg.twist.twist.linear.x,
                   msg.twist.covariance[0])

    def on_timer(self) -> None:
        self.take_sensors()  # a timer keyframe only when no IMU sample is waiting (see the module docstring)
        self.publish(self._call("timer", self.core.tick, self.get_clock().now().nanoseconds))

    def _bad_stamp(self, topic: str, t_ns: int) -> bool:
        """True (dropped and counted) for a stamp that is unset or far ahead of the node's clock."""
        problem = self.stamp_problem(t_ns)
        if problem is not None:
            self.drop(topic, problem)
        return problem is not None

    def _call(self, topic: str, method, *args):  # noqa: ANN001, ANN202 - a core input method and its result
        keys = _REJECTIONS[topic]
        before = self.core.counters
        try:
            result = method(*args)
        except FusionError as exc:
            self.drop(topic, str(exc))
            return None
        after = self.core.counters
        if after["resets"] > before["resets"]:
            reset = self.core.resets[-1]
            self.get_logger().warning(f"graph reset {reset.count} at stamp {reset.t_ns} ns ({topic}): {reset.reason}")
        rejected = False
        for name in keys:
            if after[name] > before[name]:
                self.drop(topic, name)
                rejected = True
        if topic not in ("timer", SOLVE) and not rejected:
            self.counters.accept(topic)
        return result

    # ----------------------------------------------------------------- outputs

    def publish(self, update: Update | None) -> None:
        if update is None:
            return
        estimate = update.estimate
        if estimate.t_ns < self.last_published_ns - self.jump_back_ns:
            self.last_published_ns = -1  # the estimator restarted after a clock jump (bag loop)
        if estimate.t_ns <= self.last_published_ns:
            self.counters.drop(ODOM_TOPIC, "stamp not increasing")
            return
        self.last_published_ns = estimate.t_ns
        self.last_position_sigma_m = estimate.position_sigma_m
        self.odom_pub.publish(self.odometry(estimate))
        self.counters.publish(ODOM_TOPIC)
        if self.tf_pub is not None:
            self.tf_pub.publish(TFMessage(transforms=[self.transform(estimate)]))

    def publish_diagnostics(self) -> None:
        """The input counters plus the estimator's counters and its last update, as of now."""
        stats = self.core.last_stats
        if stats is not None:
            self.set_diagnostic("update time [ms]", f"{stats.update_time_ms:.2f}")
            self.set_diagnostic("factors added (last update)", stats.factors_added)
            self.set_diagnostic("keyframes in window", stats.window_keyframes)
        for name, value in sorted(self.core.counters.items()):
            self.set_diagnostic(name, value)
        if self.last_position_sigma_m is not None:
            self.set_diagnostic("position sigma x y z [m]", " ".join(f"{s:.3f}" for s in self.last_position_sigma_m))
        scale, sigma = self.core.wheel_scale
        self.set_diagnostic("wheel scale (true speed / reading)", f"{scale:.4f} +- {sigma:.4f}")
        resets = self.core.resets
        self.set_diagnostic("resets", len(resets))
        if resets:
            self.set_diagnostic("last reset", resets[-1].reason)
        super().publish_diagnostics()

    def health_events(self) -> int:
        """Graph resets: /diagnostics is ERROR for a window after each."""
        return len(self.core.resets)

    def destroy_node(self) -> None:
        """Log the final counters (what came in, was dropped and went out) before going."""
        self.get_logger().info("final counters: " + ", ".join(f"{k} {v}" for k, v in self.counters.as_key_values()))
        super().destroy_node()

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
