"""CSV -> bag -> read back with rosbags' AnyReader: counts, samples, stamps all exact."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from bag_convert import messages as m
from bag_convert.convert import convert_sequence
from bag_convert.csv_io import read_sequence
from bag_convert.errors import DataError, OutputExistsError


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_converted_bag_reads_back_with_every_row_bit_exact_and_stamped_to_the_nanosecond(
    tmp_path, tiny_sequence, storage
):
    seq_dir = tiny_sequence
    seq = read_sequence(seq_dir)
    summary = convert_sequence(seq_dir, tmp_path / "out_bag", storage=storage, progress=False)
    expected_counts = {m.TRACE_TOPIC: len(seq.gpr.t_ns), m.IMU_TOPIC: len(seq.imu.t_ns),
                       m.WHEEL_TOPIC: len(seq.wheel.t_ns), m.GROUND_TRUTH_TOPIC: len(seq.total_station.t_ns)}
    assert dict(summary.counts) == expected_counts

    got: dict[str, list] = {topic: [] for topic in expected_counts}
    with AnyReader([tmp_path / "out_bag"]) as reader:  # fresh typestore from the bag's own definitions
        assert {c.topic: c.msgtype for c in reader.connections} == m.MSGTYPES
        for conn, t_ns, data in reader.messages():
            msg = reader.deserialize(data, conn.msgtype)
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t_ns
            got[conn.topic].append((t_ns, msg))
    assert {topic: len(v) for topic, v in got.items()} == expected_counts

    traces = got[m.TRACE_TOPIC]
    np.testing.assert_array_equal([t for t, _ in traces], seq.gpr.t_ns)
    np.testing.assert_array_equal(np.stack([msg.samples for _, msg in traces]), seq.gpr.counts)
    assert traces[0][1].header.frame_id == m.GPR_FRAME and traces[0][1].sample_interval_s == 2e-10
    imu = got[m.IMU_TOPIC]
    np.testing.assert_array_equal([t for t, _ in imu], seq.imu.t_ns)
    np.testing.assert_array_equal([[msg.linear_acceleration.x, msg.linear_acceleration.y,
                                    msg.linear_acceleration.z] for _, msg in imu], seq.imu.accel_mps2)
    np.testing.assert_array_equal([[msg.angular_velocity.x, msg.angular_velocity.y,
                                    msg.angular_velocity.z] for _, msg in imu], seq.imu.gyro_radps)
    assert imu[0][1].orientation_covariance[0] == -1.0  # REP-145: orientation not provided
    np.testing.assert_allclose(imu[0][1].angular_velocity_covariance[[0, 4, 8]], 2.28e-3**2 * 200)
    wheel = got[m.WHEEL_TOPIC]
    np.testing.assert_array_equal([msg.pose.pose.position.x for _, msg in wheel], seq.wheel.dist_m)
    assert wheel[0][1].child_frame_id == m.BASE_FRAME
    np.testing.assert_allclose([msg.twist.twist.linear.x for _, msg in wheel][5:-5], 0.5, rtol=0.05)
    gt = got[m.GROUND_TRUTH_TOPIC]
    np.testing.assert_array_equal([[msg.point.x, msg.point.y, msg.point.z] for _, msg in gt],
                                  seq.total_station.pos_m)


def test_messages_are_written_in_stamp_order_across_topics(tmp_path, tiny_sequence):
    seq_dir = tiny_sequence
    convert_sequence(seq_dir, tmp_path / "out_bag", progress=False)
    with AnyReader([tmp_path / "out_bag"]) as reader:
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == sorted(stamps)


def test_conversion_refuses_to_overwrite_an_existing_bag_unless_asked(tmp_path, tiny_sequence):
    seq_dir = tiny_sequence
    convert_sequence(seq_dir, tmp_path / "out_bag", progress=False)
    with pytest.raises(OutputExistsError, match="already exists"):
        convert_sequence(seq_dir, tmp_path / "out_bag", progress=False)
    assert convert_sequence(seq_dir, tmp_path / "out_bag", overwrite=True, progress=False).counts


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gpr_loc.cli", *args], capture_output=True, text=True, timeout=120)


def test_the_command_prints_a_per_topic_summary(tmp_path, tiny_sequence):
    seq_dir = tiny_sequence
    result = run_cli("bag-convert", str(seq_dir), "-o", str(tmp_path / "b"), "--no-progress")
    assert result.returncode == 0, result.stderr
    assert "/imu/data" in result.stdout and "600 messages" in result.stdout


@pytest.mark.parametrize("case", ["missing_file", "bag_exists"])
def test_bad_input_is_one_line_and_a_non_zero_exit(tmp_path, tiny_sequence, case):
    seq_dir = tiny_sequence
    if case == "missing_file":
        (seq_dir / "imu_meas.csv").unlink()
    else:
        (tmp_path / "b").mkdir()
    result = run_cli("bag-convert", str(seq_dir), "-o", str(tmp_path / "b"), "--no-progress")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert ("imu_meas.csv" if case == "missing_file" else "already exists") in result.stderr


def test_an_unreadable_bag_is_a_data_error_naming_it(tmp_path, tiny_sequence):
    from bag_convert.replay import open_bag

    bad = tmp_path / "broken_bag"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("not: [a bag\n")
    with pytest.raises(DataError, match="broken_bag"):
        open_bag(bad)
