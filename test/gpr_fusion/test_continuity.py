"""The published pose: never a jump, the estimated motion followed, the estimate reached."""

import gtsam
import numpy as np
import pytest

from gpr_fusion.continuity import ContinuousPose

DT_NS = 100_000_000  # updates at 10 Hz


def _pose(x, y, yaw=0.0):
    return gtsam.Pose3(gtsam.Rot3.Yaw(yaw), np.array([x, y, 0.0]))


def test_without_jumps_the_published_pose_is_the_estimate():
    follower = ContinuousPose(0.1, 0.02)
    previous = None
    for k in range(20):
        estimate = _pose(0.05 * k, 0.0, 0.01 * k)
        published = follower.follow(k * DT_NS, estimate, previous)
        previous = estimate
        assert published.equals(estimate, 1e-9)


def test_a_jump_of_the_estimate_is_closed_at_the_rate_limit_and_then_followed_exactly():
    follower = ContinuousPose(0.1, 0.02)
    follower.follow(0, _pose(0.0, 0.0), None)
    jumped = _pose(0.0, 0.5)  # standing; the estimate moves 0.5 m sideways at once
    steps = []
    last = np.zeros(3)
    for k in range(1, 80):
        published = follower.follow(k * DT_NS, jumped, jumped)
        steps.append(np.linalg.norm(published.translation() - last))
        last = published.translation()
    assert max(steps) == pytest.approx(0.01, abs=1e-9)  # 0.1 m/s over 0.1 s
    assert last == pytest.approx([0.0, 0.5, 0.0], abs=1e-9)  # reached after 50 updates


def test_a_revised_past_moves_the_estimate_but_not_the_published_motion():
    follower = ContinuousPose(0.1, 0.02)
    follower.follow(0, _pose(10.0, 0.0), None)
    turn = gtsam.Pose3(gtsam.Rot3.Yaw(0.05), np.zeros(3))  # the window's heading revised about the origin
    previous_now, estimate = turn.compose(_pose(10.0, 0.0)), turn.compose(_pose(10.05, 0.0))
    published = follower.follow(DT_NS, estimate, previous_now)
    # 5 cm forward along the old heading, plus at most one step of correction towards the estimate
    assert np.linalg.norm(published.translation() - np.array([10.05, 0.0, 0.0])) <= 0.01 + 1e-9
    assert abs(published.rotation().yaw()) <= 0.002 + 1e-9


def test_rates_of_zero_publish_the_estimate_and_a_prediction_moves_with_the_offset():
    plain = ContinuousPose(0.0, 0.0)
    assert not plain.enabled
    plain.follow(0, _pose(0.0, 0.0), None)
    assert plain.follow(DT_NS, _pose(0.0, 1.0), _pose(0.0, 0.0)).equals(_pose(0.0, 1.0), 1e-12)
    follower = ContinuousPose(0.1, 0.02)
    follower.follow(0, _pose(0.0, 0.0), None)
    published = follower.follow(DT_NS, _pose(0.0, 1.0), _pose(0.0, 1.0))
    ahead = follower.published_of(_pose(0.3, 1.0))  # an IMU-rate prediction 0.3 m past the estimate
    assert ahead.translation() == pytest.approx(published.translation() + [0.3, 0.0, 0.0])
