"""Dead nodes: SIGKILL gpr_odom in the middle of a replay; /odometry goes on, the launcher restarts it.

The whole graph runs under `gpr-loc launch --respawn` on a generated sequence replayed at 2x.
A third of the way in, gpr_odom is killed with SIGKILL (no chance to clean up). While it is
dead, /odometry must go on from IMU + wheel with no gap longer than the keyframe timer's
interval; the launcher must notice, say so and start it again; and once the new process is up,
GPR velocities must be fused again.
"""

from __future__ import annotations

import os
import re
import signal
import time

import numpy as np
import pytest

from bag_convert.convert import convert_sequence
from gpr_sim import SimConfig, simulate_to

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RATE = 2.0
DURATION_S = 50.0
KILL_AT_S = 12.0  # bag seconds after the first /odometry
TIMER_S = 0.25  # FusionConfig.keyframe_timer_interval_s: no keyframe interval is longer while IMU comes


def test_odometry_goes_on_while_gpr_odom_is_dead_and_gpr_is_fused_again_after_the_launcher_restarts_it(
    tmp_path, probe, launch_and_replay, trials
):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry

    from gpr_common.ros.convert import stamp_to_ns
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS

    seq = simulate_to(tmp_path / "data", SimConfig(site="nsh_h", seed=903, duration_s=DURATION_S))
    bag = tmp_path / "bag"
    convert_sequence(seq, bag, progress=False)
    odometry_ns: list[int] = []
    odometry_wall: list[float] = []  # when each /odometry arrived (monotonic s)
    velocity_wall: list[float] = []  # when each /gpr/velocity arrived (monotonic s)
    gpr_used: list[tuple[int, int]] = []  # the fusion node's (diagnostics stamp, gpr_used)
    fusion_last: dict[str, str] = {}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith("/gpr_fusion"):
                values = {kv.key: kv.value for kv in status.values}
                gpr_used.append((stamp_to_ns(msg.header.stamp), int(values.get("gpr_used", 0))))
                fusion_last.update(values)

    def on_odometry(msg: Odometry) -> None:
        odometry_ns.append(stamp_to_ns(msg.header.stamp))
        odometry_wall.append(time.monotonic())

    probe.node.create_subscription(Odometry, "/odometry", on_odometry, RELIABLE_QOS)
    probe.node.create_subscription(TwistWithCovarianceStamped, "/gpr/velocity",
                                   lambda m: velocity_wall.append(time.monotonic()), LINK_QOS)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, RELIABLE_QOS)
    launcher, replay = launch_and_replay(bag, RATE, ("--respawn",))
    try:
        assert probe.spin_until(lambda: odometry_ns and odometry_ns[-1] - odometry_ns[0] >= KILL_AT_S * 1e9,
                                timeout_s=120), f"no /odometry {KILL_AT_S:g} s into the replay"
        pids = re.findall(r"started gpr_odom \(pid (\d+)", launcher.output())
        assert len(pids) == 1, launcher.output()
        os.kill(int(pids[0]), signal.SIGKILL)
        killed_wall, killed_ns = time.monotonic(), odometry_ns[-1]
        velocities_before = len(velocity_wall)
        restarted = probe.spin_until(lambda: "respawning gpr_odom (restart 1)" in launcher.output(), timeout_s=10)
        assert probe.spin_until(lambda: replay.poll() is not None, timeout_s=240), "the replay did not finish"
        probe.spin_for(2.0)  # the pipeline drains; the fusion node's last /diagnostics comes with its clock
    finally:
        if replay.poll() is None:
            replay.send_signal(signal.SIGINT)
        _, replay_err = replay.communicate(timeout=30)
    assert replay.returncode == 0, replay_err
    output = launcher.output()
    stamps = np.array(odometry_ns)
    after_kill = stamps[stamps >= killed_ns]
    longest_gap_s = float(np.diff(after_kill).max()) * 1e-9
    new_velocities = [t for t in velocity_wall if t > killed_wall]
    # bag time of the new process's first velocity: the stamp of the last /odometry that came before it
    first_new_ns = (odometry_ns[max(int(np.searchsorted(odometry_wall, new_velocities[0])) - 1, 0)]
                    if new_velocities else None)
    used_at_restart = max([n for t, n in gpr_used if first_new_ns is not None and t <= first_new_ns] or [0])
    used_at_end = gpr_used[-1][1] if gpr_used else 0
    checks = {
        "odometry continues": bool(after_kill.size > 0 and (stamps[-1] - killed_ns) * 1e-9 > 20
                                   and longest_gap_s <= TIMER_S),
        "restart reported": restarted and "gpr_odom exited with code -9" in output
        and output.count("respawning gpr_odom") == 1,
        "GPR fused again": bool(new_velocities) and used_at_end > used_at_restart,
    }
    print(f"dead gpr_odom: {checks}; longest /odometry gap after the kill {longest_gap_s:.3f} s over "
          f"{(stamps[-1] - killed_ns) * 1e-9:.1f} s; /gpr/velocity {velocities_before} before the kill, "
          f"{len(new_velocities)} after; gpr_used {used_at_restart} at the restart, {used_at_end} at the end; fusion "
          f"resets {fusion_last.get('resets')} (last: {fusion_last.get('last reset')}); GPR counters "
          f"{ {k: v for k, v in fusion_last.items() if 'gpr' in k and v != '0'} }")
    trials.record("dead nodes", "gpr_fusion", "gpr_odom SIGKILLed mid-replay: /odometry continues on IMU + wheel",
                  tried=1, survived=int(checks["odometry continues"]))
    trials.record("dead nodes", "launcher", "gpr_odom SIGKILLed: --respawn restarts it and reports the restart",
                  tried=1, survived=int(checks["restart reported"]))
    trials.record("dead nodes", "gpr_odom", "restarted gpr_odom: its GPR velocities are fused again",
                  tried=1, survived=int(checks["GPR fused again"]))
    assert all(checks.values()), (checks, output)
    assert launcher.proc.poll() is None, output
    assert launcher.interrupt() == 0, launcher.output()
