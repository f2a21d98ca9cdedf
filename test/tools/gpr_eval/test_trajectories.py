"""Lateral steps against known answers; TUM files read back by evo."""

import numpy as np
import pytest
from evo.tools import file_interface

from gpr_eval.ate import AteResult
from gpr_eval.trajectories import lateral_steps, step_summary, write_tum

S_NS = 1_000_000_000


def _line(n=50, speed_mps=0.5, dt_s=0.2):
    t_ns = 1_600_000_000 * S_NS + (np.arange(n) * dt_s * S_NS).astype(np.int64)
    p = np.zeros((n, 3))
    p[:, 0] = speed_mps * dt_s * np.arange(n)
    return t_ns, p


def _aligned(t_ns, est, gt):
    """An ATE result whose estimate is already in the ground truth's frame."""
    return AteResult(0.0, t_ns, np.zeros(len(t_ns)), est, gt, np.eye(3), np.zeros(3))


def test_a_sideways_jump_on_a_straight_track_is_one_lateral_step_of_its_size():
    t_ns, gt = _line()
    est = gt.copy()
    est[30:, 1] += 0.15  # the estimate jumps 15 cm to the left between stamps 29 and 30
    steps = lateral_steps(_aligned(t_ns, est, gt))
    assert steps.max() == pytest.approx(0.15, abs=0.01)
    assert step_summary(_aligned(t_ns, est, gt))["steps_over_10cm"] == 1


def test_moving_along_the_track_is_no_lateral_step_and_at_a_standstill_every_move_counts():
    t_ns, gt = _line()
    est = gt.copy()
    est[:, 0] *= 1.1  # 10 % too fast: along the track only
    assert lateral_steps(_aligned(t_ns, est, gt)).max() < 1e-9
    standing = np.zeros_like(gt)
    moved = standing.copy()
    moved[20:, 0] += 0.2  # a standing cart whose estimate moves forward 20 cm at once
    steps = lateral_steps(_aligned(t_ns, moved, standing))
    assert steps.max() == pytest.approx(0.2, abs=0.01) and int(np.sum(steps > 0.1)) == 1


def test_stamps_further_apart_than_the_gap_make_no_step():
    t_ns, gt = _line()
    t_ns[25:] += 10 * S_NS  # a 10 s hole in the ground truth
    est = gt.copy()
    est[25:, 1] += 0.5
    assert lateral_steps(_aligned(t_ns, est, gt), max_gap_s=0.5).max() < 0.05


def test_a_tum_file_reads_back_with_evo_to_the_nanosecond_and_micrometre(tmp_path):
    t_ns, p = _line(n=5)
    t_ns[2] += 123_456_789
    angle = np.linspace(0.0, 1.0, 5)
    q = np.stack([np.zeros(5), np.zeros(5), np.sin(angle / 2), np.cos(angle / 2)], axis=1)
    traj = file_interface.read_tum_trajectory_file(str(write_tum(tmp_path / "a" / "est.tum", t_ns, p, q)))
    np.testing.assert_allclose(traj.timestamps, t_ns * 1e-9, rtol=0, atol=1e-6)
    np.testing.assert_allclose(traj.positions_xyz, p, atol=1e-6)
    np.testing.assert_allclose(traj.orientations_quat_wxyz, q[:, [3, 0, 1, 2]], atol=1e-8)
    stamps = [line.split()[0] for line in (tmp_path / "a" / "est.tum").read_text().splitlines()]
    assert stamps[2] == f"{t_ns[2] // S_NS}.{t_ns[2] % S_NS:09d}"
