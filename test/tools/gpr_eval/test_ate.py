"""ATE after SE(3) alignment, Weighted-ATE and track length against answers known by construction."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gpr_eval.ate import match_to_ground_truth, position_ate, track_length_m, weighted_ate
from gpr_eval.errors import TrajectoryError

T0_NS = 1_600_000_000 * 10**9


def lawnmower(n: int = 400, dt_ns: int = 100_000_000) -> tuple[np.ndarray, np.ndarray]:
    """A planar cart track: lanes with turns, stamps 0.1 s apart."""
    t = T0_NS + np.arange(n, dtype=np.int64) * dt_ns
    s = np.arange(n) * 0.05
    return t, np.stack([4.0 * np.sin(s / 3.0) + s, 3.0 * np.cos(s / 2.0), np.zeros(n)], axis=1)


def test_a_rotated_and_translated_copy_of_the_ground_truth_has_zero_ate():
    t, p = lawnmower()
    R = Rotation.from_euler("zyx", [73.0, 4.0, -2.0], degrees=True).as_matrix()
    gt = p @ R.T + np.array([12.0, -7.5, 1.3])
    result = position_ate(t, p, t, gt)
    assert result.ate_m == pytest.approx(0.0, abs=1e-9)
    assert result.n_matched == t.size
    np.testing.assert_allclose(result.R_gt_est, R, atol=1e-9)
    np.testing.assert_allclose(result.align(p), gt, atol=1e-9)


def test_an_offset_alignment_cannot_remove_gives_its_rms_as_ate():
    t, p = lawnmower()
    sign = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    est = p + np.stack([np.zeros(t.size), np.zeros(t.size), 0.07 * sign], axis=1)  # +-7 cm in z on a flat track
    assert position_ate(t, est, t, p).ate_m == pytest.approx(0.07, rel=1e-4)


def test_ground_truth_between_poses_is_matched_by_linear_interpolation():
    t, p = lawnmower()
    t_line = t[:50]
    line = np.stack([np.arange(50) * 0.1, np.zeros(50), np.zeros(50)], axis=1)  # 1 m/s along x
    gt_t = t_line[:-1] + 30_000_000
    gt = line[:-1] + [0.03, 0.0, 0.0]
    stamps, est, truth = match_to_ground_truth(t_line, line, gt_t, gt)
    np.testing.assert_array_equal(stamps, gt_t)
    np.testing.assert_allclose(est, truth, atol=1e-12)


def test_ground_truth_inside_a_hole_of_the_estimate_is_not_matched():
    t, p = lawnmower()
    keep = (np.arange(t.size) < 100) | (np.arange(t.size) >= 120)  # a 2.1 s hole
    stamps, _, _ = match_to_ground_truth(t[keep], p[keep], t + 50_000_000, p, max_gap_s=0.5)
    inside = (t + 50_000_000 > t[99]) & (t + 50_000_000 < t[120])
    assert not np.isin(stamps, (t + 50_000_000)[inside]).any()
    assert stamps.size == t.size - 1 - inside.sum()


def test_too_few_matched_poses_give_a_nan_ate_not_an_error():
    t, p = lawnmower(20)
    result = position_ate(t[:5], p[:5], t, p, min_matched=10)
    assert np.isnan(result.ate_m)


def test_weighted_ate_is_the_length_weighted_mean_of_eq_7():
    assert weighted_ate([0.2, 0.5], [100.0, 300.0]) == pytest.approx((0.2 * 100 + 0.5 * 300) / 400)
    assert weighted_ate([0.3], [12.0]) == pytest.approx(0.3)


def test_weighted_ate_is_nan_when_a_trajectory_has_no_ate():
    assert np.isnan(weighted_ate([0.2, float("nan")], [100.0, 50.0]))
    assert np.isnan(weighted_ate([], []))


def test_weighted_ate_refuses_lengths_that_are_not_positive():
    with pytest.raises(TrajectoryError, match="lengths must be positive"):
        weighted_ate([0.2, 0.3], [10.0, 0.0])


def test_track_length_of_a_noisy_line_with_stops_and_a_dropout_is_the_line_length():
    rng = np.random.default_rng(3)
    t = T0_NS + np.arange(500, dtype=np.int64) * 200_000_000  # 5 Hz for 100 s
    x = np.clip((np.arange(500) - 100) * 0.1, 0.0, 30.0)  # 20 s standing, 30 m at 0.5 m/s, then standing
    p = np.stack([x, np.zeros(500), np.ones(500)], axis=1) + rng.normal(0.0, 0.002, (500, 3))
    keep = (np.arange(500) < 200) | (np.arange(500) > 215)  # 3.2 s without line of sight
    assert track_length_m(t[keep], p[keep]) == pytest.approx(30.0, rel=0.01)
    raw = np.sum(np.linalg.norm(np.diff(p[keep], axis=0), axis=1))
    assert raw > 30.6  # summing the raw chords would count the noise


def test_stamps_that_do_not_increase_name_the_position():
    t, p = lawnmower(10)
    t[5] = t[4]
    with pytest.raises(TrajectoryError, match="stamp 5"):
        position_ate(t, p, t, p)
