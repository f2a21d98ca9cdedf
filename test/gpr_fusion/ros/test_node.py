"""A short generated bag through preproc -> saliency -> odom -> fusion: /odometry a robot can use."""

from __future__ import annotations

import signal
import subprocess
import sys

import numpy as np
import pytest

from bag_convert.convert import convert_sequence
from gpr_sim import SimConfig, simulate_to

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("nodes", [("gpr_fusion",), ("gpr_preproc", "gpr_saliency", "gpr_odom", "gpr_fusion")],
                         ids=["fusion_alone", "whole_graph"])
def test_a_replayed_bag_gives_odometry_with_ros_frames_increasing_stamps_finite_covariance_and_tf(
    tmp_path, probe, nodes
):
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from tf2_msgs.msg import TFMessage

    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS

    seq = simulate_to(tmp_path / "data", SimConfig(site="nsh_h", seed=901, duration_s=25.0))
    bag = tmp_path / "bag"
    convert_sequence(seq, bag, progress=False)
    odometry: list = []
    transforms: list = []
    velocities: list = []
    probe.node.create_subscription(Odometry, "/odometry", odometry.append, RELIABLE_QOS)
    probe.node.create_subscription(TFMessage, "/tf", transforms.append, RELIABLE_QOS)
    probe.node.create_subscription(TwistWithCovarianceStamped, "/gpr/velocity", velocities.append, LINK_QOS)
    launcher = subprocess.Popen([sys.executable, "-m", "gpr_loc.cli", "launch", "--use-sim-time", "--fail-fast",
                                 "--log-dir", str(tmp_path / "logs"), "--nodes", *nodes], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    try:
        inputs = ["/imu/data"] + (["/gpr/trace", "/wheel/odometry:2"] if "gpr_odom" in nodes else ["/wheel/odometry"])
        replay = subprocess.Popen([sys.executable, "-m", "gpr_loc.cli", "replay", str(bag), "--rate", "2",
                                   "--wait-for", *inputs],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        probe.spin_until(lambda: replay.poll() is not None, timeout_s=120)
        probe.spin_for(3.0)
        assert replay.returncode == 0, replay.stderr.read()
        assert launcher.poll() is None, launcher.stdout.read()
    finally:
        launcher.send_signal(signal.SIGINT)
        output = launcher.communicate(timeout=30)[0]
    assert launcher.returncode == 0, output
    assert len(odometry) > 50
    assert {m.header.frame_id for m in odometry} == {"odom"}
    assert {m.child_frame_id for m in odometry} == {"base_link"}
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in odometry]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    for m in odometry:
        pose_cov = np.array(m.pose.covariance).reshape(6, 6)
        twist_cov = np.array(m.twist.covariance).reshape(6, 6)
        assert np.all(np.isfinite(pose_cov)) and np.all(np.isfinite(twist_cov))
        assert np.all(np.diag(pose_cov) > 0) and np.allclose(pose_cov, pose_cov.T, atol=1e-9)
    if "gpr_odom" in nodes:
        assert velocities, "no GPR velocity reached the fusion node's topic"
    tf_frames = {(t.header.frame_id, t.child_frame_id) for msg in transforms for t in msg.transforms}
    assert tf_frames == {("odom", "base_link")}
    for spec in nodes:
        assert "Traceback" not in (tmp_path / "logs" / f"{spec}.log").read_text()
