"""The benchmark's probe: when IMU messages and /odometry arrive, and the nodes' final counters.

    python -m gpr_eval.ros.probe --out FILE [--idle 0.7] [--clock-bump 1.2]

- It subscribes to /imu/data only once another node (the fusion node) has, so the replayer's
  wait for subscribers still waits for the graph; it keeps, for every IMU message and every
  /odometry, its header stamp, the time this probe handled it (``time.monotonic_ns``) and the
  time the middleware received it (the message info's ``received_timestamp``, system clock,
  one clock for every process of the host). An /odometry made by the IMU-count trigger
  carries the stamp of the IMU sample that triggered it, so the difference of the two
  receptions is the graph's latency; unlike the handling times it does not grow when this
  probe itself falls behind (it does at 5x: docs/DESIGN.md, section 4.9).
- Nodes publish /diagnostics on their ROS clock, which stops with the replay: once no IMU
  message came for ``--idle`` seconds, the probe publishes one /clock ``--clock-bump`` seconds
  after the last IMU stamp, so every node publishes its final counters, which it keeps.
- On SIGINT/SIGTERM it writes FILE (JSON) and exits 0.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from gpr_common.ros.cdr import stamp_from_cdr
from gpr_common.ros.convert import ns_to_stamp, stamp_to_ns

IMU_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gpr_eval.ros.probe")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--idle", type=float, default=0.7)
    parser.add_argument("--clock-bump", type=float, default=1.2)
    args = parser.parse_args(argv)
    stop = {"requested": False}

    def request_stop(*_: object) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    rclpy.init(args=[sys.argv[0]], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("gpr_bench_probe")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    imu: list[tuple[int, int, int]] = []  # (header stamp, handled monotonic ns, received system ns)
    odom: list[tuple[int, int, int]] = []
    diagnostics: dict[str, dict[str, str]] = {}
    state = {"imu_sub": None, "last_imu_wall": None, "bumped": False}

    # raw: only the stamp is read (decoding every Imu cost this probe 11 % of a core at 5x)
    def on_imu(data: bytes, info: dict) -> None:
        imu.append((stamp_from_cdr(data, "/imu/data"), time.monotonic_ns(), int(info["received_timestamp"])))
        sub = state["imu_sub"]
        for _ in range(1000):  # take what else is waiting: one executor cycle per message falls behind at 5x
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            stamp_ns = stamp_from_cdr(taken[0], "/imu/data")
            imu.append((stamp_ns, time.monotonic_ns(), int(taken[1]["received_timestamp"])))
        state["last_imu_wall"] = time.monotonic()

    def on_odom(msg: Odometry, info: dict) -> None:
        odom.append((stamp_to_ns(msg.header.stamp), time.monotonic_ns(), int(info["received_timestamp"])))

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    node.create_subscription(Odometry, "/odometry", on_odom, RELIABLE)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, RELIABLE)
    clock_pub = node.create_publisher(Clock, "/clock", 10)
    try:
        while not stop["requested"]:
            executor.spin_once(timeout_sec=0.02)
            if state["imu_sub"] is None and node.count_subscribers("/imu/data") >= 1:
                state["imu_sub"] = node.create_subscription(Imu, "/imu/data", on_imu, IMU_QOS, raw=True)
            last = state["last_imu_wall"]
            if not state["bumped"] and last is not None and time.monotonic() - last > args.idle:
                clock_pub.publish(Clock(clock=ns_to_stamp(imu[-1][0] + int(args.clock_bump * 1e9))))
                state["bumped"] = True
    finally:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"imu": imu, "odometry": odom, "diagnostics": diagnostics}) + "\n")
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
