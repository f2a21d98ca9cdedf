"""gpr_msgs builds, imports, and a message of each type crosses between two processes intact."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest

pytestmark = pytest.mark.ros

PUBLISHER = textwrap.dedent(
    """
    import array, sys
    import rclpy
    from gpr_msgs.msg import BScanPair, GprTrace, SaliencyDecision
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Header

    rclpy.init()
    node = rclpy.create_node("msg_publisher")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    header = Header(stamp=Time(sec=1613063708, nanosec=123456789), frame_id="gpr_link")
    msgs = {
        "/t/trace": GprTrace(header=header, samples=array.array("h", [-32768, -1, 0, 1, 32767]),
                             sample_interval_s=2e-10, counts_to_mv=50 / 32767),
        "/t/pair": BScanPair(header=header, prev_stamp=Time(sec=1613063707, nanosec=999999999),
                             pair_index=2**40, rows=2, cols=3, trace_interval_s=0.05,
                             prev=array.array("f", [0.5, -1.25, 3.0, 4.0, 5.0, 6.0]),
                             curr=array.array("f", [1e-3, 2e3, -3.5, 0.0, 1.0, 2.0])),
        "/t/decision": SaliencyDecision(header=header, pair_index=7, salient=True, score=0.875,
                                        threshold=0.5, model_id="hvs:0123abcd"),
    }
    pubs = {topic: node.create_publisher(type(m), topic, qos) for topic, m in msgs.items()}
    for topic, msg in msgs.items():
        pubs[topic].publish(msg)
    sys.stdin.readline()  # the test says when it has received everything
    node.destroy_node()
    rclpy.try_shutdown()
    """
)


def test_each_gpr_msgs_type_crosses_between_two_processes_intact(tmp_path, probe):
    import subprocess

    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from gpr_msgs.msg import BScanPair, GprTrace, SaliencyDecision

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got: dict[str, object] = {}
    for topic, kind in (("/t/trace", GprTrace), ("/t/pair", BScanPair), ("/t/decision", SaliencyDecision)):
        probe.node.create_subscription(kind, topic, lambda m, t=topic: got.__setitem__(t, m), qos)
    script = tmp_path / "publisher.py"
    script.write_text(PUBLISHER)
    publisher = subprocess.Popen([sys.executable, str(script)], stdin=subprocess.PIPE)
    try:
        assert probe.spin_until(lambda: len(got) == 3, timeout_s=30), f"received {sorted(got)}"
    finally:
        publisher.communicate(b"done\n", timeout=30)
    trace, pair, decision = got["/t/trace"], got["/t/pair"], got["/t/decision"]
    assert trace.header.stamp.sec == 1613063708 and trace.header.stamp.nanosec == 123456789
    assert list(trace.samples) == [-32768, -1, 0, 1, 32767]
    assert trace.sample_interval_s == 2e-10 and trace.counts_to_mv == 50 / 32767
    assert pair.pair_index == 2**40 and (pair.rows, pair.cols) == (2, 3)
    assert pair.prev_stamp.nanosec == 999999999
    np.testing.assert_array_equal(np.frombuffer(pair.curr, np.float32),
                                  np.array([1e-3, 2e3, -3.5, 0.0, 1.0, 2.0], np.float32))
    np.testing.assert_array_equal(np.frombuffer(pair.prev, np.float32),
                                  np.array([0.5, -1.25, 3.0, 4.0, 5.0, 6.0], np.float32))
    assert decision.salient and decision.score == 0.875 and decision.model_id == "hvs:0123abcd"
