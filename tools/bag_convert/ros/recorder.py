"""The recorder: writes chosen topics of a running graph to a rosbag2 bag, as received.

Subscriptions are raw (the CDR bytes go to the bag untouched) and reliable with a deep history;
each message is stored at its receive time on the node's clock (sim time under `use_sim_time`),
as rosbag2 does. Topic types come from graph discovery, so a topic is recorded once a publisher
for it exists.
"""

from __future__ import annotations

import signal
import sys
import time
from collections import Counter
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.rosbag2 import StoragePlugin, Writer

from bag_convert.errors import OutputExistsError
from bag_convert.ros.replayer import message_class
from bag_convert.typestore import gpr_typestore

RECORD_QOS = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


def record(out: Path, topics: list[str], *, duration_s: float | None = None, use_sim_time: bool = False,
           storage: str = "mcap", ready_file: Path | None = None) -> Counter[str]:
    """Record until SIGINT/SIGTERM (or `duration_s` of wall time); returns the count per topic."""
    out = Path(out)
    if out.exists():
        raise OutputExistsError(f"{out}: already exists")
    stop = {"requested": False}

    def request_stop(*_: object) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    args = [sys.argv[0], "--ros-args", "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("gpr_recorder")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    store = gpr_typestore()
    counts: Counter[str] = Counter()
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(out, version=9, storage_plugin=plugin)
    writer.open()
    connections: dict[str, object] = {}
    try:
        pending = set(topics)
        t_end = None if duration_s is None else time.monotonic() + duration_s
        if ready_file is not None:
            Path(ready_file).write_text("ready\n")
        while not stop["requested"] and (t_end is None or time.monotonic() < t_end):
            if pending:
                for name, types in node.get_topic_names_and_types():
                    if name in pending and types:
                        _subscribe(node, writer, store, name, types[0], connections, counts)
                        pending.discard(name)
            executor.spin_once(timeout_sec=0.05)
        return counts
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()


def _subscribe(node, writer, store, topic, msgtype, connections, counts) -> None:  # noqa: ANN001
    connections[topic] = writer.add_connection(topic, msgtype, typestore=store)

    def on_message(data: bytes) -> None:
        writer.write(connections[topic], node.get_clock().now().nanoseconds, data)
        counts[topic] += 1

    node.create_subscription(message_class(msgtype), topic, on_message, RECORD_QOS, raw=True)
