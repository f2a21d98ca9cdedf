"""gpr_odom node: /gpr/bscan_pair + /gpr/saliency (+ /wheel/odometry) -> /gpr/velocity.

A thin adapter around `gpr_odom.inference.OdomEstimator`:

- ``gate: true`` (intermittent fusion): pairs and decisions are joined by pair index in a
  bounded buffer (`gpr_odom.matching.PairMatcher`; either may come first, stale entries are
  dropped and counted); only pairs decided salient are estimated.
- ``gate: false`` (continuous fusion): every pair is estimated on arrival; decisions are counted
  and ignored.
- ``direction_source: wheel``: the sign of the speed is the sign of the wheel encoder's
  displacement over the pair interval (from /wheel/odometry twist.linear.x); a pair whose
  interval the wheel history does not cover is dropped and counted. ``none``: unsigned speed.
  The wheel subscription is polled (`gpr_common.ros.polling`): its messages are taken in a batch
  before each estimate and every `WHEEL_POLL_S` of wall time, and read from their CDR bytes, so
  the 50 Hz stream (250 Hz at 5x replay) does not wake the node once per message.

Output: geometry_msgs/TwistWithCovarianceStamped, twist.linear.x = distance / dt of the two
window stamps, stamped at the interval midpoint, frame `frame_id` (base_link), variance in
covariance[0] (`gpr_odom.velocity`), `unobserved_variance` on the other diagonal entries.
Malformed messages are dropped and counted per reason (window_shape, data_length, non_finite,
trace_interval, interval_not_positive, stamp_unset / stamp_future / stamp_duplicate /
stamp_backwards (`gpr_common.stamps`), duplicate_index, stale_index, stale_no_decision,
stale_no_pair, no_wheel_direction, velocity_stamp_not_increasing, undecodable CDR, ...), on /diagnostics; the
node never dies on one. A pair stamp more than 1 s behind the last one is a restarted stream
(a bag loop): accepted, counted as a restart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Header

from gpr_common import stamps
from gpr_common.errors import MessageError
from gpr_common.ros.cdr import wheel_from_cdr
from gpr_common.ros.convert import from_float32_field, ns_to_stamp, stamp_to_ns
from gpr_common.ros.node import GprNode
from gpr_common.ros.polling import PolledGroup, take_waiting
from gpr_common.ros.qos import LINK_QOS, SENSOR_QOS
from gpr_common.ros.runner import run_node
from gpr_msgs.msg import BScanPair, SaliencyDecision
from gpr_odom.config import OdomConfig
from gpr_odom.errors import OdomInputError
from gpr_odom.inference import OdomEstimator
from gpr_odom.matching import PairMatcher
from gpr_odom.velocity import WheelDirection, velocity_from_distance

PAIR_TOPIC = "/gpr/bscan_pair"
DECISION_TOPIC = "/gpr/saliency"
WHEEL_TOPIC = "/wheel/odometry"
VELOCITY_TOPIC = "/gpr/velocity"
WHEEL_JUMP_BACK_NS = 1_000_000_000  # a wheel stamp this far back is a restarted stream (bag loop)
PAIR_JUMP_BACK_NS = 1_000_000_000  # so is a pair stamp this far back
WHEEL_POLL_S = 0.1  # wall time between two takes of the waiting wheel messages


@dataclass(frozen=True, eq=False)
class _Pair:
    """A checked pair waiting for estimation: windows (R, W) float32, stamps int ns."""

    index: int
    t_prev_ns: int
    t_curr_ns: int
    prev: np.ndarray
    curr: np.ndarray


class OdomNode(GprNode[OdomConfig]):
    watched_rates = ("pair_expected_rate_hz", "decision_expected_rate_hz")

    def __init__(self) -> None:
        super().__init__("gpr_odom", OdomConfig)
        cfg = self.config
        self.estimator = OdomEstimator.from_file(cfg.weights or None, site=cfg.site or None,
                                                 num_threads=cfg.num_threads)
        self.matcher = PairMatcher(cfg.match_buffer)
        self.direction = (
            WheelDirection(history_s=cfg.wheel_history_s) if cfg.direction_source == "wheel" else None
        )
        self.gated_out = 0
        self.restarts = 0
        self.pair_order = stamps.StampOrder(jump_back_ns=PAIR_JUMP_BACK_NS)
        self.stream_restarts = 0
        self.last_velocity_ns: int | None = None
        self.pub = self.create_publisher(TwistWithCovarianceStamped, VELOCITY_TOPIC, LINK_QOS)
        self.subscribe(BScanPair, PAIR_TOPIC, self.on_pair, LINK_QOS)
        self.subscribe(SaliencyDecision, DECISION_TOPIC, self.on_decision, LINK_QOS)
        self.watch(PAIR_TOPIC, "pair_expected_rate_hz", 0.0)  # pairs pause a window's worth at every trace gap
        self.watch(DECISION_TOPIC, "decision_expected_rate_hz", 0.0)
        self.wheel_sub = None
        if self.direction is not None:
            self.wheel_sub = self.create_subscription(Odometry, WHEEL_TOPIC, self.on_wheel, SENSOR_QOS, raw=True,
                                                      callback_group=PolledGroup())
            self.create_timer(WHEEL_POLL_S, self.take_wheel, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.set_diagnostic("model", self.estimator.model_id)
        self.set_diagnostic("mode", "intermittent (gated)" if cfg.gate else "continuous (every pair)")
        self.set_diagnostic("site", cfg.site or "unknown (blind scale)")
        self.get_logger().info(
            f"GPR-OdomNet {self.estimator.model_id}, gate {cfg.gate}, site {cfg.site or 'unknown'}, "
            f"direction from {cfg.direction_source}"
        )

    # --- inputs ---

    def on_pair(self, msg: BScanPair) -> None:
        self.counters.receive(PAIR_TOPIC)
        pair = self._check_pair(msg)
        if pair is None:
            return
        self.counters.accept(PAIR_TOPIC)
        if not self.config.gate:
            self.estimate_and_publish(pair)
            return
        self._handle(self.matcher.add("pair", pair.index, pair), PAIR_TOPIC)

    def on_decision(self, msg: SaliencyDecision) -> None:
        self.counters.receive(DECISION_TOPIC)
        problem = self.stamp_problem(stamp_to_ns(msg.header.stamp))
        if problem is None and not (math.isfinite(msg.score) and math.isfinite(msg.threshold)):
            problem = "non_finite"
        if problem is not None:
            self.drop(DECISION_TOPIC, problem)
            return
        self.counters.accept(DECISION_TOPIC)
        if self.config.gate:
            self._handle(self.matcher.add("decision", int(msg.pair_index), bool(msg.salient)), DECISION_TOPIC)

    def on_wheel(self, data: bytes) -> None:
        """(Not called by the executor: the subscription is polled.) One message, as if taken."""
        self.take_wheel([data])

    def take_wheel(self, messages: list[bytes] | None = None) -> None:
        """Push `messages` (CDR) and every wheel message waiting on the subscription into the history."""
        assert self.direction is not None and self.wheel_sub is not None
        for data in take_waiting(self.wheel_sub, messages or []):
            self.counters.receive(WHEEL_TOPIC)
            try:
                t_ns, v_mps, _ = wheel_from_cdr(data, WHEEL_TOPIC)
            except MessageError:
                self.drop(WHEEL_TOPIC, "undecodable")
                continue
            problem = self.stamp_problem(t_ns)
            if problem is not None:
                self.drop(WHEEL_TOPIC, problem)
                continue
            last = self.direction.last_stamp_ns
            if last is not None and t_ns < last - WHEEL_JUMP_BACK_NS:
                self.direction.clear()
            try:
                self.direction.push(t_ns, v_mps)
            except OdomInputError as exc:
                self.drop(WHEEL_TOPIC, "stamp_backwards" if "increase" in str(exc) else "non_finite")
                continue
            self.counters.accept(WHEEL_TOPIC)

    def _check_pair(self, msg: BScanPair) -> _Pair | None:
        rows, cols = int(msg.rows), int(msg.cols)
        want = (self.estimator.rows, self.estimator.window_traces)
        if (rows, cols) != want:
            self.drop(PAIR_TOPIC, f"window_shape {rows}x{cols} (model {want[0]}x{want[1]})")
            return None
        prev, curr = from_float32_field(msg.prev), from_float32_field(msg.curr)
        if prev.size != rows * cols or curr.size != rows * cols:
            self.drop(PAIR_TOPIC, "data_length")
            return None
        if not (np.isfinite(prev).all() and np.isfinite(curr).all()):
            self.drop(PAIR_TOPIC, "non_finite")
            return None
        problem, order = self.pair_problem(msg, self.pair_order)
        if problem is not None:
            self.drop(PAIR_TOPIC, problem)
            return None
        t_prev, t_curr = stamp_to_ns(msg.prev_stamp), stamp_to_ns(msg.header.stamp)
        self.pair_order.accept(t_curr)
        if order == stamps.JUMP_BACK:
            self.stream_restarts += 1
            self.last_velocity_ns = None
            self.set_diagnostic("restarts (pair stamp jumped back)", self.stream_restarts)
        return _Pair(int(msg.pair_index), t_prev, t_curr, prev.reshape(rows, cols), curr.reshape(rows, cols))

    def _handle(self, events, topic: str) -> None:
        if events.restarted:
            self.restarts += 1
            self.set_diagnostic("match buffer resets (pair index jumped back)", self.restarts)
        if events.refused is not None:
            self.drop(topic, f"{events.refused}_index")
        if events.stale["pair"]:
            for _ in range(events.stale["pair"]):
                self.drop(PAIR_TOPIC, "stale_no_decision")
        if events.stale["decision"]:
            for _ in range(events.stale["decision"]):
                self.drop(DECISION_TOPIC, "stale_no_pair")
        for pair, salient in events.matched:
            if salient:
                self.estimate_and_publish(pair)
            else:
                self.gated_out += 1
                self.set_diagnostic("pairs gated out (not salient)", self.gated_out)

    # --- output ---

    def estimate_and_publish(self, pair: _Pair) -> None:
        sign = 1.0
        if self.direction is not None:
            self.take_wheel()
            d = self.direction.direction(pair.t_prev_ns, pair.t_curr_ns)
            if d is None:
                self.drop(PAIR_TOPIC, "no_wheel_direction")
                return
            sign = d
        try:
            est = self.estimator.estimate(pair.prev, pair.curr)
            vel = velocity_from_distance(sign * est.dist_m, est.variance_m2, pair.t_prev_ns, pair.t_curr_ns)
        except OdomInputError as exc:
            self.drop(PAIR_TOPIC, "estimate_failed")
            self.get_logger().warning(f"pair {pair.index}: {exc}")
            return
        if self.last_velocity_ns is not None and vel.t_ns <= self.last_velocity_ns:
            self.drop(PAIR_TOPIC, "velocity_stamp_not_increasing")
            return
        self.last_velocity_ns = vel.t_ns
        header = Header(stamp=ns_to_stamp(vel.t_ns), frame_id=self.config.frame_id)
        out = TwistWithCovarianceStamped(header=header)
        out.twist.twist.linear.x = vel.v_fwd_mps
        cov = np.zeros(36)
        cov[[7, 14, 21, 28, 35]] = self.config.unobserved_variance
        cov[0] = vel.variance_m2ps2
        out.twist.covariance = cov
        self.pub.publish(out)
        self.counters.publish(VELOCITY_TOPIC)


def main() -> None:
    raise SystemExit(run_node(OdomNode))


if __name__ == "__main__":
    main()
