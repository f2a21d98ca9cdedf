"""Clock jumps: `gpr-loc replay --loop` sends the clock and every stream back to the bag's start.

Every node must notice the jump and start over (preproc: a fresh trace window; saliency and
odom: a new pair stream; fusion: one graph restart from the origin), and the second pass must
give the same trajectory as the first.
"""

from __future__ import annotations

import signal

import numpy as np
import pytest

from bag_convert.convert import convert_sequence
from gpr_sim import SimConfig, simulate_to

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RATE = 2.0
DURATION_S = 25.0
# The passes publish the same poses at the same stamps, except where a late GPR factor was attached in
# one pass and not yet in the other (by arrival time): there, up to 8 cm apart in the trials, and the
# same again a few keyframes later.
SAME_M = 0.001  # for 90 % of the stamps
NEAR_M = 0.15  # for all


def test_after_each_bag_loop_every_node_starts_over_and_the_second_pass_repeats_the_first_trajectory(
    tmp_path, probe, launch_and_replay, trials
):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry

    from gpr_common.ros.convert import stamp_to_ns
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS

    seq = simulate_to(tmp_path / "data", SimConfig(site="nsh_h", seed=904, duration_s=DURATION_S))
    bag = tmp_path / "bag"
    convert_sequence(seq, bag, progress=False)
    passes: list[list[tuple[int, np.ndarray]]] = [[]]  # per pass: (stamp, position)
    velocities: list[list[int]] = [[]]  # per pass of /odometry: GPR velocity stamps
    diagnostics: dict[str, dict[str, str]] = {}

    def on_odometry(msg: Odometry) -> None:
        t_ns, p = stamp_to_ns(msg.header.stamp), msg.pose.pose.position
        if passes[-1] and t_ns < passes[-1][-1][0]:
            passes.append([])
            velocities.append([])
        passes[-1].append((t_ns, np.array([p.x, p.y, p.z])))

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            diagnostics[status.name.split("/")[-1]] = {kv.key: kv.value for kv in status.values}

    probe.node.create_subscription(Odometry, "/odometry", on_odometry, RELIABLE_QOS)
    probe.node.create_subscription(TwistWithCovarianceStamped, "/gpr/velocity",
                                   lambda m: velocities[-1].append(stamp_to_ns(m.header.stamp)), LINK_QOS)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, RELIABLE_QOS)
    launcher, replay = launch_and_replay(bag, RATE, ("--fail-fast",), replay_flags=("--loop",))
    try:
        # stop 2 s before the end of the second pass: no third pass starts
        assert probe.spin_until(lambda: len(passes) >= 2, timeout_s=120), "no second pass of /odometry"
        end_ns = passes[0][-1][0]
        assert probe.spin_until(lambda: passes[-1][-1][0] >= end_ns - 2 * 10**9, timeout_s=60)
        replay.send_signal(signal.SIGINT)
        probe.spin_for(1.5)  # the last diagnostics
    finally:
        if replay.poll() is None:
            replay.send_signal(signal.SIGINT)
        replay.communicate(timeout=30)
    alive = launcher.proc.poll() is None
    assert len(passes) == 2, [len(p) for p in passes]
    first = dict((t, p) for t, p in passes[0])
    common = [(first[t], p) for t, p in passes[1] if t in first]
    diff_m = np.array([np.linalg.norm(a - b) for a, b in common])
    fusion, preproc = diagnostics.get("gpr_fusion", {}), diagnostics.get("gpr_preproc", {})
    checks = {
        "gpr_preproc": int(preproc.get("dropped /gpr/trace (reset: stamp jumped back)", 0)) == 1,
        "gpr_saliency": int(diagnostics.get("gpr_saliency", {}).get("restarts (pair stamp jumped back)", 0)) == 1,
        "gpr_odom": int(diagnostics.get("gpr_odom", {}).get("restarts (pair stamp jumped back)", 0)) == 1
        and len(velocities[1]) > 0,
        "gpr_fusion": fusion.get("resets") == "1" and "jumped back" in fusion.get("last reset", "")
        and len(common) > 0.9 * len(passes[1]) and bool(diff_m.size) and float(np.percentile(diff_m, 90)) <= SAME_M
        and float(diff_m.max()) <= NEAR_M,
    }
    print(f"clock jump: {checks}; passes of {[len(p) for p in passes]} /odometry, {len(common)} at common stamps, "
          f"position difference p90 {np.percentile(diff_m, 90) if diff_m.size else float('nan'):.4f} m, max "
          f"{diff_m.max() if diff_m.size else float('nan'):.4f} m; GPR velocities "
          f"{[len(v) for v in velocities]}; fusion resets {fusion.get('resets')} ({fusion.get('last reset')})")
    for node, ok in checks.items():
        case = ("bag loop: one restart, second pass repeats the first trajectory" if node == "gpr_fusion"
                else "bag loop: starts over once")
        trials.record("clock jumps", node, case, tried=1, survived=int(ok and alive))
    assert alive, launcher.output()
    assert all(checks.values()), (checks, diagnostics)
    for log in (tmp_path / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log
