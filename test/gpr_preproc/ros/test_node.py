"""The gpr_preproc node: traces in, the batch chain's pairs out, bad traces dropped and counted."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gpr_preproc.bscan import make_pairs
from gpr_preproc.config import PreprocConfig

pytestmark = pytest.mark.ros


def test_traces_in_give_the_batch_pairs_out_with_stamps_and_indices(probe, start_process, make_sequence):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp, to_int16_field
    from gpr_common.ros.qos import RELIABLE_QOS
    from gpr_msgs.msg import BScanPair, GprTrace

    t_ns, counts = make_sequence(300, seed=3, gaps=(180,))
    expected = make_pairs(t_ns, counts, PreprocConfig())
    assert len(expected) > 10
    pairs: list = []
    diagnostics: list = []
    probe.node.create_subscription(BScanPair, "/gpr/bscan_pair", pairs.append, RELIABLE_QOS)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, RELIABLE_QOS)
    pub = probe.node.create_publisher(GprTrace, "/gpr/trace", RELIABLE_QOS)
    node = start_process(sys.executable, "-m", "gpr_preproc.ros.node", name="gpr_preproc")
    assert probe.spin_until(lambda: pub.get_subscription_count() == 1, timeout_s=30), node.output()
    probe.spin_for(1.0)  # the node's side of the match may come a little later than ours

    def trace(t: int, samples: np.ndarray) -> GprTrace:
        return GprTrace(header=Header(stamp=ns_to_stamp(t), frame_id="gpr_link"), samples=to_int16_field(samples),
                        sample_interval_s=2e-10, counts_to_mv=50 / 32767)

    for i, (t, row) in enumerate(zip(t_ns.tolist(), counts, strict=True)):
        pub.publish(trace(t, row))
        if i == 50:
            pub.publish(trace(t + 1, row[:100]))  # wrong length: dropped
            pub.publish(trace(t - 10**6, row))  # stamp backwards: dropped
        probe.spin_for(0.002)
    assert probe.spin_until(lambda: len(pairs) >= len(expected), timeout_s=20), (len(pairs), node.output())
    probe.spin_for(0.5)
    assert [p.pair_index for p in pairs] == [e.pair_index for e in expected]
    assert [p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in pairs] == [e.t_curr_ns for e in expected]
    assert [p.prev_stamp.sec * 10**9 + p.prev_stamp.nanosec for p in pairs] == [e.t_prev_ns for e in expected]
    for got, want in zip(pairs, expected, strict=True):
        assert (got.rows, got.cols) == want.curr.shape
        np.testing.assert_allclose(np.frombuffer(got.curr, np.float32).reshape(want.curr.shape), want.curr,
                                   atol=1e-5 * np.abs(want.curr).max())

    def counted() -> dict[str, str]:
        if not diagnostics:
            return {}
        return {kv.key: kv.value for kv in diagnostics[-1].status[0].values}

    probe.spin_until(lambda: counted().get("published /gpr/bscan_pair") == str(len(expected)), timeout_s=5)
    values = counted()
    assert values["dropped /gpr/trace (wrong_length)"] == "1"
    assert values["dropped /gpr/trace (stamp_backwards)"] == "1"
    assert values["received /gpr/trace"] == str(len(t_ns) + 2)
    assert values["published /gpr/bscan_pair"] == str(len(expected))
    assert node.proc.poll() is None
    assert node.interrupt() == 0
    assert "Traceback" not in node.output()
