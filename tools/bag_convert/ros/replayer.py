"""The replayer: plays a bag into the graph with its stored types and stamps, and /clock.

Every message goes out as the bag's CDR bytes (`publish_raw`: no re-serialisation), reliable
with a deep history, so nothing is dropped here; at the end it reports the count per topic.
Before the first message it waits until the subscribers it was told to expect have matched
(DDS discovery takes 0.1-3 s and volatile messages sent before that are lost).
"""

from __future__ import annotations

import importlib
import signal
import sys
import time
from collections import Counter
from dataclasses import dataclass

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from bag_convert.errors import DataError
from bag_convert.replay import bag_topics, open_bag, schedule
from gpr_common.ros.convert import ns_to_stamp

REPLAY_QOS = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


@dataclass(frozen=True)
class ReplayOptions:
    """How to play a bag. `wait_for` maps a topic to the number of subscribers to wait for."""

    rate: float = 1.0
    start_s: float = 0.0
    loop: bool = False
    wait_for: tuple[tuple[str, int], ...] = ()
    wait_timeout_s: float = 30.0
    # bag time between two /clock messages: every sim-time node wakes for each (at 0.01 s, 500 a second at
    # 5x replay, the saliency node spent half its CPU on them); the offline mirror is gpr_eval.config
    clock_period_s: float = 0.05
    # After the subscribers matched here, their side of the match may lag: a best-effort reader drops
    # what comes from a writer it has not matched yet (0.5 s lost the first few messages of a 5x
    # replay on a loaded 2-core machine).
    settle_s: float = 1.5
    linger_s: float = 0.5  # after the last message, before the publishers go: the transport delivers the tail


def message_class(msgtype: str) -> type:
    """`pkg/msg/Name` -> the rclpy message class (import pkg.msg; getattr Name)."""
    package, _, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        raise DataError(f"message type {msgtype} is not installed in this environment") from None


class Replayer:
    """Publishes one bag; `run()` returns the per-topic counts of what it published."""

    def __init__(self, node: Node, executor: SingleThreadedExecutor, bag, options: ReplayOptions) -> None:
        self.node, self.executor, self.options = node, executor, options
        self.reader = open_bag(bag)
        self.topics = bag_topics(self.reader)
        self.publishers = {t.name: node.create_publisher(message_class(t.msgtype), t.name, REPLAY_QOS)
                           for t in self.topics}
        self.clock_pub = node.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.counts: Counter[str] = Counter()
        self.stop_requested = False

    def wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.options.wait_timeout_s
        for topic, expected in self.options.wait_for:
            if topic not in self.publishers:
                raise DataError(f"--wait-for {topic}: the bag has no such topic")
            while self.publishers[topic].get_subscription_count() < expected:
                if time.monotonic() > deadline:
                    have = self.publishers[topic].get_subscription_count()
                    raise DataError(f"{topic}: {have} of {expected} subscribers matched within "
                                    f"{self.options.wait_timeout_s:g} s")
                if self.stop_requested:
                    return
                self.executor.spin_once(timeout_sec=0.05)
        if self.options.wait_for:
            time.sleep(self.options.settle_s)

    def _sleep_until(self, wall_due_s: float) -> None:
        while not self.stop_requested:
            left = wall_due_s - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(left, 0.05))

    def play_once(self) -> None:
        wall0 = time.monotonic()
        last_clock_ns = None
        period_ns = int(self.options.clock_period_s * 1e9)
        for msg in schedule(self.reader, rate=self.options.rate, start_s=self.options.start_s):
            self._sleep_until(wall0 + msg.due_s)
            if self.stop_requested:
                return
            if last_clock_ns is None or msg.t_ns - last_clock_ns >= period_ns or msg.t_ns < last_clock_ns:
                self.clock_pub.publish(Clock(clock=ns_to_stamp(msg.t_ns)))
                last_clock_ns = msg.t_ns
            self.publishers[msg.topic].publish(msg.data)
            self.counts[msg.topic] += 1

    def run(self) -> Counter[str]:
        self.wait_for_subscribers()
        self.play_once()
        while self.options.loop and not self.stop_requested:
            self.play_once()
        return self.counts


def replay(bag, options: ReplayOptions, *, node_name: str = "gpr_replayer") -> Counter[str]:
    """Play `bag` in this process (own rclpy context, SIGINT/SIGTERM stop it); returns the counts."""
    rclpy.init(args=sys.argv[:1], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(node_name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    player = None
    try:
        player = Replayer(node, executor, bag, options)

        def stop(*_: object) -> None:
            player.stop_requested = True

        signal.signal(signal.SIGINT, stop)
        signal.signal(signal.SIGTERM, stop)
        counts = player.run()
        for publisher in player.publishers.values():  # reliable subscribers get the tail too
            publisher.wait_for_all_acked(Duration(seconds=5.0))
        time.sleep(options.linger_s)  # best-effort ones send no acknowledgement
        return counts
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
