"""The gpr_odom node: pairs and decisions in, /gpr/velocity out for exactly the gated pairs."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gpr_odom.inference import OdomEstimator

pytestmark = pytest.mark.ros

T0 = 1_700_000_000 * 10**9
STEP_NS = 400_000_000
SALIENT = {1, 3, 4, 8}
N_PAIRS = 10


def stamp_ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def make_pairs(n: int) -> list[tuple[int, int, int, np.ndarray, np.ndarray]]:
    """(index, t_prev_ns, t_curr_ns, prev, curr) of n consecutive pairs of random windows."""
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        t_prev = T0 + i * STEP_NS
        out.append((i, t_prev, t_prev + STEP_NS + i, rng.normal(0, 1, (201, 64)).astype(np.float32),
                    rng.normal(0, 1, (201, 64)).astype(np.float32)))
    return out


def run_node(probe, start_process, weights, *, gate: bool, direction: str,
             wheel_speed_mps: float | None = None, decisions: bool = True, extra: tuple = ()):
    """Start the node, feed it the pairs (decisions interleaved in both orders), collect /gpr/velocity."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp, to_float32_field
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS
    from gpr_msgs.msg import BScanPair, SaliencyDecision

    got: list = []
    diagnostics: list = []
    probe.node.create_subscription(TwistWithCovarianceStamped, "/gpr/velocity", got.append, LINK_QOS)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, RELIABLE_QOS)
    pair_pub = probe.node.create_publisher(BScanPair, "/gpr/bscan_pair", LINK_QOS)
    decision_pub = probe.node.create_publisher(SaliencyDecision, "/gpr/saliency", LINK_QOS)
    wheel_pub = probe.node.create_publisher(Odometry, "/wheel/odometry", RELIABLE_QOS)
    node = start_process(sys.executable, "-m", "gpr_odom.ros.node", "--ros-args", "-p", f"weights:={weights}",
                         "-p", f"gate:={'true' if gate else 'false'}", "-p", f"direction_source:={direction}",
                         "-p", "site:=nsh_b", *extra, name="gpr_odom")
    wanted = 2 if direction == "none" else 3
    ready = probe.spin_until(lambda: pair_pub.get_subscription_count() + decision_pub.get_subscription_count()
                             + wheel_pub.get_subscription_count() >= wanted, timeout_s=30)
    assert ready, node.output()
    if wheel_speed_mps is not None:  # 50 Hz over the pairs' span, paced (best effort on the node's side)
        probe.spin_for(1.0)
        for k in range(0, (N_PAIRS + 2) * 20):
            odom = Odometry(header=Header(stamp=ns_to_stamp(T0 + k * 20_000_000), frame_id="odom"),
                            child_frame_id="base_link")
            odom.twist.twist.linear.x = wheel_speed_mps
            wheel_pub.publish(odom)
            if k % 10 == 0:
                probe.spin_for(0.01)
        probe.spin_for(0.5)

    def pair_msg(i, t_prev, t_curr, prev, curr):
        return BScanPair(header=Header(stamp=ns_to_stamp(t_curr), frame_id="gpr_link"),
                         prev_stamp=ns_to_stamp(t_prev), pair_index=i, rows=201, cols=64,
                         trace_interval_s=0.05, prev=to_float32_field(prev), curr=to_float32_field(curr))

    def decision_msg(i, t_curr):
        return SaliencyDecision(header=Header(stamp=ns_to_stamp(t_curr)), pair_index=i, salient=i in SALIENT,
                                score=0.9 if i in SALIENT else 0.1, threshold=0.5, model_id="test")

    pairs = make_pairs(N_PAIRS)
    for i, t_prev, t_curr, prev, curr in pairs:
        if decisions and i % 2 == 0:
            decision_pub.publish(decision_msg(i, t_curr))
        pair_pub.publish(pair_msg(i, t_prev, t_curr, prev, curr))
        if decisions and i % 2 == 1:
            decision_pub.publish(decision_msg(i, t_curr))
        probe.spin_for(0.02)
    bad = pair_msg(99, T0, T0 + 1, pairs[0][3][:100], pairs[0][4][:100])  # wrong window shape: dropped
    bad.rows = 100
    pair_pub.publish(bad)
    expected = len(SALIENT) if gate else N_PAIRS
    probe.spin_until(lambda: len(got) >= expected, timeout_s=20)

    def counted() -> dict[str, str]:
        mine = [d for d in diagnostics if d.status and d.status[0].name == "gpr_loc/gpr_odom"]
        return {kv.key: kv.value for kv in mine[-1].status[0].values} if mine else {}

    probe.spin_until(lambda: "dropped /gpr/bscan_pair (window_shape 100x64 (model 201x64))" in counted(), 5)
    assert counted()["dropped /gpr/bscan_pair (window_shape 100x64 (model 201x64))"] == "1"
    assert counted()["published /gpr/velocity"] == str(expected)
    assert node.proc.poll() is None, node.output()
    assert node.interrupt() == 0
    assert "Traceback" not in node.output()
    return got, pairs


def check_velocities(got, pairs, weights, indices, sign: float) -> None:
    est = OdomEstimator.from_file(weights, site="nsh_b")
    midpoints = [pairs[i][1] + (pairs[i][2] - pairs[i][1]) // 2 for i in indices]
    assert [stamp_ns(m.header.stamp) for m in got] == midpoints
    for msg, i in zip(got, indices, strict=True):
        _, t_prev, t_curr, prev, curr = pairs[i]
        offline = est.estimate(prev, curr)
        dt_s = (t_curr - t_prev) * 1e-9
        assert msg.header.frame_id == "base_link"
        assert msg.twist.twist.linear.x == pytest.approx(sign * offline.dist_m / dt_s, rel=1e-4, abs=1e-6)
        cov = np.asarray(msg.twist.covariance).reshape(6, 6)
        assert cov[0, 0] == pytest.approx(offline.variance_m2 / dt_s**2, rel=1e-4)
        np.testing.assert_array_equal(np.diag(cov)[1:], 1e6)
        assert not (cov - np.diag(np.diag(cov))).any()


@pytest.mark.slow
def test_with_the_gate_on_only_salient_pairs_come_out_in_either_arrival_order(
    probe, start_process, tiny_weights
):
    got, pairs = run_node(probe, start_process, tiny_weights, gate=True, direction="none")
    check_velocities(got, pairs, tiny_weights, sorted(SALIENT), sign=1.0)


@pytest.mark.slow
def test_with_the_gate_off_every_pair_comes_out_without_waiting_for_decisions(
    probe, start_process, tiny_weights
):
    got, pairs = run_node(probe, start_process, tiny_weights, gate=False, direction="none", decisions=False)
    check_velocities(got, pairs, tiny_weights, list(range(N_PAIRS)), sign=1.0)


@pytest.mark.slow
def test_the_wheel_gives_the_sign_of_the_speed_when_the_cart_goes_backwards(
    probe, start_process, tiny_weights
):
    got, pairs = run_node(probe, start_process, tiny_weights, gate=True, direction="wheel",
                          wheel_speed_mps=-0.5)
    check_velocities(got, pairs, tiny_weights, sorted(SALIENT), sign=-1.0)


def test_missing_weights_stop_the_node_at_start_with_one_line(start_process, tmp_path):
    node = start_process(sys.executable, "-m", "gpr_odom.ros.node", "--ros-args", "-p",
                         f"weights:={tmp_path / 'none.pt'}", name="gpr_odom")
    assert node.proc.wait(timeout=60) == 2
    assert f"error: {tmp_path / 'none.pt'}: weights file not found" in node.output()
    assert "Traceback" not in node.output()
