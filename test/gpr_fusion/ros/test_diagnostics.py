"""The fusion node's /diagnostics as an operator sees them, on a remapped IMU topic: OK while the sensors come,
ERROR while the IMU is silent, OK again once it is back; IMU messages in another frame than imu_frame counted."""

from __future__ import annotations

import sys
import time

import pytest

pytestmark = pytest.mark.ros


def test_a_remapped_imu_is_received_and_its_silence_turns_the_fusion_node_error_then_ok(probe, start_process):
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    from gpr_common.ros.convert import ns_to_stamp
    from gpr_common.ros.qos import RELIABLE_QOS, SENSOR_QOS

    reports: list = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        reports.extend(s for s in msg.status if s.name == "gpr_loc/gpr_fusion")

    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, RELIABLE_QOS)
    imu_pub = probe.node.create_publisher(Imu, "/robot/imu", SENSOR_QOS)
    stray = probe.node.create_publisher(Imu, "/imu/data", SENSOR_QOS)  # the default name: must not be read
    wheel_pub = probe.node.create_publisher(Odometry, "/wheel/odometry", SENSOR_QOS)
    node = start_process(sys.executable, "-m", "gpr_fusion.ros.node", "--ros-args", "-r", "/imu/data:=/robot/imu",
                         "-p", "diagnostics_period_s:=0.2", "-p", "diagnostics_window_s:=2.0",
                         "-p", "imu_expected_rate_hz:=150.0", "-p", "wheel_expected_rate_hz:=40.0",
                         "-p", "imu_frame:=imu_link", name="gpr_fusion")
    assert probe.spin_until(lambda: imu_pub.get_subscription_count() == 1, timeout_s=30), node.output()
    assert stray.get_subscription_count() == 0

    def drive(seconds: float, *, imu: bool) -> None:
        end = time.monotonic() + seconds
        k = 0
        while time.monotonic() < end:
            stamp = ns_to_stamp(probe.node.get_clock().now().nanoseconds)
            if imu:
                msg = Imu()
                msg.header.stamp, msg.header.frame_id = stamp, "base_link"
                msg.linear_acceleration.z = 9.81
                imu_pub.publish(msg)
            if k % 4 == 0:
                wheel = Odometry()
                wheel.header.stamp = stamp
                wheel.twist.covariance[0] = 1e-4
                wheel_pub.publish(wheel)
            k += 1
            probe.executor.spin_once(timeout_sec=0)  # the diagnostics coming in
            time.sleep(0.004)

    def state() -> tuple[str, str, dict[str, str]]:
        last = reports[-1]
        return last.level, last.message, {kv.key: kv.value for kv in last.values}

    drive(3.0, imu=True)
    level, message, values = state()
    assert level == b"\x00" and values["level"] == "OK", message
    assert int(values["received /imu/data"]) > 200  # what came on /robot/imu, under the input's name
    assert float(values["rate /imu/data [Hz]"]) > 50
    assert int(values["imu frame_id mismatches"]) > 200  # sent as base_link, imu_frame says imu_link: used, counted
    assert values["wheel scale (true speed / reading)"] == "1.0000 +- 0.0300"  # a standing cart: still the prior
    drive(2.5, imu=False)
    level, message, values = state()
    assert level == b"\x02" and "/imu/data silent for" in message, message
    drive(4.0, imu=True)
    level, message, values = state()
    assert values["level"] == "OK", message
    assert node.interrupt() == 0
    assert "Traceback" not in node.output()
    assert node.output().count("frame_id 'base_link', expected 'imu_link'") == 1  # warned once
