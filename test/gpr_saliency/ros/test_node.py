"""The gpr_saliency node: one decision per good pair, the offline gate's; bad pairs dropped and counted."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gpr_saliency.inference import SaliencyGate

pytestmark = pytest.mark.ros


def test_every_good_pair_gets_the_offline_gates_decision_and_bad_ones_are_counted(
    probe, start_process, tmp_path, small_cfg, weights_writer
):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp, to_float32_field
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS
    from gpr_msgs.msg import BScanPair, SaliencyDecision

    path = weights_writer(tmp_path / "hvs.pt", small_cfg, threshold=0.5, seed=3)
    gate = SaliencyGate.from_file(path)
    rng = np.random.default_rng(0)
    shape = (small_cfg.rows, small_cfg.window_traces)
    good = [
        (rng.normal(size=shape).astype(np.float32), rng.normal(size=shape).astype(np.float32))
        for _ in range(12)
    ]
    decisions: list = []
    diagnostics: list = []
    probe.node.create_subscription(SaliencyDecision, "/gpr/saliency", decisions.append, LINK_QOS)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, RELIABLE_QOS)
    pub = probe.node.create_publisher(BScanPair, "/gpr/bscan_pair", LINK_QOS)
    node = start_process(
        sys.executable,
        "-m",
        "gpr_saliency.ros.node",
        "--ros-args",
        "-p",
        f"weights:={path}",
        "-p",
        "diagnostics_period_s:=0.2",
        name="gpr_saliency",
    )
    assert probe.spin_until(lambda: pub.get_subscription_count() == 1, timeout_s=30), node.output()

    def pair(
        index: int, prev: np.ndarray, curr: np.ndarray, rows: int = shape[0], cols: int = shape[1]
    ) -> BScanPair:
        t_ns = 1_700_000_000 * 10**9 + index * 400_000_000
        return BScanPair(
            header=Header(stamp=ns_to_stamp(t_ns), frame_id="gpr_link"),
            prev_stamp=ns_to_stamp(t_ns - 400_000_000),
            pair_index=index,
            rows=rows,
            cols=cols,
            trace_interval_s=0.05,
            prev=to_float32_field(prev),
            curr=to_float32_field(curr),
        )

    nan = good[0][0].copy()
    nan[2, 3] = np.nan
    for i, (prev, curr) in enumerate(good):
        pub.publish(pair(i, prev, curr))
        if i == 5:
            pub.publish(pair(100, prev, curr, rows=shape[0] - 1))  # wrong shape
            pub.publish(pair(101, prev[:-1], curr))  # prev one row short
            pub.publish(pair(102, nan, curr))  # a NaN
        probe.spin_for(0.01)
    assert probe.spin_until(lambda: len(decisions) >= len(good), timeout_s=20), (
        len(decisions),
        node.output(),
    )
    probe.spin_for(0.3)
    assert [d.pair_index for d in decisions] == list(range(len(good)))
    for d, (prev, curr) in zip(decisions, good, strict=True):
        want = gate.decide(prev, curr)
        assert d.score == pytest.approx(want.score, abs=1e-6)
        assert d.salient == want.salient and d.threshold == pytest.approx(0.5)
        assert d.model_id == gate.model_id
        assert d.header.frame_id == "gpr_link"
        assert (
            d.header.stamp.sec * 10**9 + d.header.stamp.nanosec
            == 1_700_000_000 * 10**9 + d.pair_index * 400_000_000
        )

    def counted() -> dict[str, str]:
        if not diagnostics:
            return {}
        return {kv.key: kv.value for kv in diagnostics[-1].status[0].values}

    probe.spin_until(lambda: counted().get("published /gpr/saliency") == str(len(good)), timeout_s=5)
    values = counted()
    assert values["dropped /gpr/bscan_pair (wrong_shape)"] == "1"
    assert values["dropped /gpr/bscan_pair (wrong_length)"] == "1"
    assert values["dropped /gpr/bscan_pair (non_finite)"] == "1"
    assert values["received /gpr/bscan_pair"] == str(len(good) + 3)
    assert values["model"] == gate.model_id
    assert node.proc.poll() is None
    assert node.interrupt() == 0
    assert "Traceback" not in node.output()


def test_a_missing_weights_file_stops_the_node_with_one_line_and_exit_code_2(start_process, tmp_path):
    node = start_process(
        sys.executable,
        "-m",
        "gpr_saliency.ros.node",
        "--ros-args",
        "-p",
        f"weights:={tmp_path / 'none.pt'}",
        name="gpr_saliency",
    )
    assert node.proc.wait(timeout=60) == 2
    out = node.output()
    assert "weights file not found" in out and "Traceback" not in out
