"""The launcher starts the whole graph, one process per node, and stops it cleanly."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import pytest

from gpr_graph.graph import GRAPH, NodeSpec
from gpr_graph.launcher import Launcher, LaunchOptions

pytestmark = pytest.mark.ros


def test_launcher_starts_every_node_and_all_exit_0_within_5_s_of_sigint(tmp_path, probe):
    log_dir = tmp_path / "logs"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "gpr_loc.cli", "launch", "--log-dir", str(log_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
    )
    expected = {spec.name for spec in GRAPH}
    try:
        seen = probe.spin_until(lambda: expected <= set(probe.node.get_node_names()), timeout_s=30)
        assert seen, f"nodes on the graph: {sorted(probe.node.get_node_names())}"
        assert launcher.poll() is None
        t0 = time.monotonic()
        launcher.send_signal(signal.SIGINT)
        rc = launcher.wait(timeout=10)
        stop_s = time.monotonic() - t0
    finally:
        if launcher.poll() is None:
            launcher.kill()
    output = launcher.stdout.read().decode() + _log_tails(log_dir)  # the nodes' logs too: where one hung
    assert rc == 0, output
    assert stop_s < 5.0, output
    assert "all nodes exited 0" in output
    for spec in GRAPH:
        log = (log_dir / f"{spec.name}.log").read_text()
        assert "Traceback" not in log, log


def _log_tails(log_dir, lines: int = 20) -> str:
    tails = []
    for spec in GRAPH:
        path = log_dir / f"{spec.name}.log"
        text = path.read_text().splitlines()[-lines:] if path.is_file() else ["(no log)"]
        tails.append(f"\n--- {path.name} (last {lines} lines) ---\n" + "\n".join(text))
    return "".join(tails)


def test_launcher_with_fail_fast_stops_the_graph_when_a_node_dies(tmp_path, probe):
    params = tmp_path / "bad.yaml"
    # diagnostics_period_s <= 0 makes rclpy refuse the timer: the node dies at start-up
    params.write_text("gpr_odom:\n  ros__parameters:\n    diagnostics_period_s: -1.0\n")
    launcher = subprocess.run(
        [sys.executable, "-m", "gpr_loc.cli", "launch", "--params", str(params), "--fail-fast",
         "--log-dir", str(tmp_path / "logs")],
        capture_output=True, text=True, timeout=60,
    )
    assert launcher.returncode == 1
    assert "gpr_odom exited with code" in launcher.stderr


def test_a_remap_in_the_params_file_renames_the_topic_for_the_nodes_the_launcher_starts(tmp_path, probe):
    from sensor_msgs.msg import Imu

    from gpr_common.ros.qos import SENSOR_QOS

    params = tmp_path / "robot.yaml"
    params.write_text("gpr_loc_launch:\n  remap:\n    /imu/data: /robot/imu\n"
                      "gpr_fusion:\n  ros__parameters:\n    publish_tf: false\n")
    robot, default = (probe.node.create_publisher(Imu, name, SENSOR_QOS) for name in ("/robot/imu", "/imu/data"))
    launcher = subprocess.Popen(
        [sys.executable, "-m", "gpr_loc.cli", "launch", "--params", str(params), "--nodes", "gpr_fusion",
         "--log-dir", str(tmp_path / "logs")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert probe.spin_until(lambda: robot.get_subscription_count() == 1, timeout_s=30)
        assert default.get_subscription_count() == 0
    finally:
        launcher.send_signal(signal.SIGINT)
        output = launcher.communicate(timeout=15)[0].decode()
    assert launcher.returncode == 0, output
    assert "gpr_loc_launch" not in (tmp_path / "logs" / "node_params.yaml").read_text()


def test_respawn_waits_longer_after_each_quick_exit_in_a_row():
    from gpr_graph.launcher import RESPAWN_MAX_DELAY_S, respawn_delay_s

    assert respawn_delay_s(0) == 0.0  # it had run for a while: at once
    assert [respawn_delay_s(n) for n in (1, 2, 3)] == [0.5, 1.0, 2.0]
    assert respawn_delay_s(50) == RESPAWN_MAX_DELAY_S


def test_launcher_with_respawn_backs_off_a_node_that_dies_at_start_up(tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("gpr_odom:\n  ros__parameters:\n    diagnostics_period_s: -1.0\n")
    launcher = subprocess.Popen(
        [sys.executable, "-m", "gpr_loc.cli", "launch", "--params", str(params), "--respawn", "--nodes", "gpr_odom",
         "--log-dir", str(tmp_path / "logs")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
    )
    time.sleep(8.0)  # the node dies within seconds of each start; count how often it was restarted
    launcher.send_signal(signal.SIGINT)
    output = launcher.communicate(timeout=30)[0].decode()
    restarts = output.count("respawning gpr_odom")
    assert 1 <= restarts <= 5, output  # not every 0.1 s
    assert "in 0.5 s: it died 1 time(s) in a row soon after start" in output


def test_launcher_refuses_a_params_file_with_an_unknown_key_before_starting_anything(tmp_path):
    params = tmp_path / "typo.yaml"
    params.write_text("gpr_fusion:\n  ros__parameters:\n    imu_samples_per_keyfrme: 20\n")
    result = subprocess.run([sys.executable, "-m", "gpr_loc.cli", "launch", "--params", str(params)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert str(params) in result.stderr and "imu_samples_per_keyfrme" in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_nodes_do_not_outlive_a_launcher_that_was_killed(tmp_path, probe):
    launcher = subprocess.Popen(
        [sys.executable, "-m", "gpr_loc.cli", "launch", "--nodes", "gpr_odom", "--log-dir", str(tmp_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        assert probe.spin_until(lambda: "gpr_odom" in probe.node.get_node_names(), timeout_s=30)
    finally:
        launcher.send_signal(signal.SIGKILL)
        launcher.wait()
    assert probe.spin_until(lambda: "gpr_odom" not in probe.node.get_node_names(), timeout_s=15)


def test_a_node_that_does_not_stop_in_the_grace_period_gets_its_stacks_into_its_log(tmp_path, probe,
                                                                                     stuck_node_module):
    spec = NodeSpec(name="stuck_teardown", package="test", executable="stuck", module=stuck_node_module,
                    config="gpr_preproc.config:PreprocConfig", summary="a node whose teardown hangs")
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    use_sim_time: false\n")
    lines: list[str] = []
    # grace 0.5 s: SIGUSR1 and SIGTERM then, SIGKILL 2 s later, before the node's own 3 s teardown timeout
    launcher = Launcher(LaunchOptions(params_file=params, log_dir=tmp_path / "logs", nodes=(spec,), grace_s=0.5),
                        log=lines.append)
    runner = threading.Thread(target=launcher.run)
    runner.start()
    try:
        assert probe.spin_until(lambda: "stuck_teardown" in probe.node.get_node_names(), timeout_s=30), lines
    finally:
        launcher.request_stop()
        runner.join(timeout=30)
    log = (tmp_path / "logs" / "stuck_teardown.log").read_text()
    assert any(ln.startswith("stuck_teardown did not stop in time: sending SIGTERM (its threads' stacks are in")
               for ln in lines), lines
    assert "in destroy_node" in log.split("Timeout (0:00:03)!")[0], log  # SIGUSR1's dump, before any of the timeout's
    # SIGKILL 2.5 s after the stop, or, on a machine slow enough to delay the launcher, the node's own 3 s timeout
    assert lines[-1] in ("stopped: stuck_teardown exited -9", "stopped: stuck_teardown exited 1"), lines
