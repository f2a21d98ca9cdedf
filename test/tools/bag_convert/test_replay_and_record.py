"""The replayer delivers every message in order with /clock; the recorder writes all it hears."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from bag_convert import messages as m
from bag_convert.convert import convert_sequence
from bag_convert.csv_io import read_sequence
from bag_convert.tum import read_tum

pytestmark = pytest.mark.ros


def gpr_loc(*args: str) -> list[str]:
    return [sys.executable, "-m", "gpr_loc.cli", *args]


@pytest.mark.parametrize("rate", [1.0, 5.0])
def test_replay_delivers_every_imu_and_trace_message_in_order_with_clock_advancing(
    tmp_path, tiny_sequence, probe, rate
):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from bag_convert.ros.replayer import REPLAY_QOS, ReplayOptions
    from gpr_msgs.msg import GprTrace

    bag = tmp_path / "bag"
    convert_sequence(tiny_sequence, bag, progress=False)
    seq = read_sequence(tiny_sequence)
    got: dict[str, list[int]] = {m.IMU_TOPIC: [], m.TRACE_TOPIC: [], "/clock": []}

    def stamp(msg) -> int:
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec

    probe.node.create_subscription(Imu, m.IMU_TOPIC, lambda msg: got[m.IMU_TOPIC].append(stamp(msg)), REPLAY_QOS)
    probe.node.create_subscription(GprTrace, m.TRACE_TOPIC, lambda msg: got[m.TRACE_TOPIC].append(stamp(msg)),
                                   REPLAY_QOS)
    probe.node.create_subscription(Clock, "/clock", lambda msg: got["/clock"].append(
        msg.clock.sec * 10**9 + msg.clock.nanosec), 10)
    t0 = time.monotonic()
    replay = subprocess.Popen(gpr_loc("replay", str(bag), "--rate", str(rate), "--wait-for", m.IMU_TOPIC,
                                      m.TRACE_TOPIC), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe.spin_until(lambda: replay.poll() is not None, timeout_s=60)
    probe.spin_until(lambda: len(got[m.IMU_TOPIC]) >= len(seq.imu.t_ns), timeout_s=5)
    out, err = replay.communicate(timeout=10)
    assert replay.returncode == 0, err
    assert got[m.IMU_TOPIC] == seq.imu.t_ns.tolist()
    assert got[m.TRACE_TOPIC] == seq.gpr.t_ns.tolist()
    assert f"published {len(seq.imu.t_ns):>8} {m.IMU_TOPIC}" in out
    clock = got["/clock"]
    period_ns = int(ReplayOptions().clock_period_s * 1e9)
    bag_span_s = (seq.imu.t_ns[-1] - seq.gpr.t_ns[0]) * 1e-9
    assert len(clock) >= 0.8 * bag_span_s / (period_ns * 1e-9) and clock == sorted(clock)
    assert clock[0] <= seq.imu.t_ns[0] + period_ns and clock[-1] >= seq.imu.t_ns[-1] - period_ns
    assert time.monotonic() - t0 > bag_span_s / rate  # the bag's timing, scaled by the rate


def test_the_recorder_writes_every_message_it_hears_and_exports_tum(tmp_path, tiny_sequence, start_process):
    bag, rec = tmp_path / "bag", tmp_path / "rec"
    convert_sequence(tiny_sequence, bag, progress=False)
    seq = read_sequence(tiny_sequence)
    ready = tmp_path / "ready"
    recorder = start_process(*gpr_loc("record", "-o", str(rec), m.IMU_TOPIC, m.GROUND_TRUTH_TOPIC,
                                      "--ready-file", str(ready)), name="recorder")
    deadline = time.monotonic() + 30
    while not ready.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    replay = subprocess.run(gpr_loc("replay", str(bag), "--rate", "5", "--wait-for", m.IMU_TOPIC,
                                    m.GROUND_TRUTH_TOPIC), capture_output=True, text=True, timeout=60)
    assert replay.returncode == 0, replay.stderr
    time.sleep(1.0)
    assert recorder.interrupt() == 0, recorder.output()
    assert f"recorded {len(seq.imu.t_ns):>8} {m.IMU_TOPIC}" in recorder.output()
    t_ns, p_m, quat = read_tum(rec / "ground_truth.tum")
    np.testing.assert_array_equal(t_ns, seq.total_station.t_ns)
    np.testing.assert_allclose(p_m, seq.total_station.pos_m, atol=1e-6)
    np.testing.assert_array_equal(quat, np.tile([0.0, 0.0, 0.0, 1.0], (len(t_ns), 1)))


def test_replaying_a_missing_bag_is_one_line_and_exit_2(tmp_path):
    result = subprocess.run(gpr_loc("replay", str(tmp_path / "nope")), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "no such bag" in result.stderr and "Traceback" not in result.stderr
