"""The estimator end to end on noise-free known motions, and its bookkeeping."""

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import B, V, X

from gpr_fusion import FusionConfig, FusionEstimator, FusionInputError
from gpr_fusion.frames import pose_cov_ros

S_NS = 1_000_000_000
#: 18 s: start at rest, speed up to 1 m/s, cruise on a slight curve
SHORT = [(1.0, 0.0, 0.0), (2.0, 0.5, 0.0), (15.0, 0.0, 0.05)]


def _gpr_factors(estimator: FusionEstimator) -> list[tuple[int, ...]]:
    """Keys of the 1-D (GPR) factors the estimator added."""
    graph = estimator.recorded_factors
    return [tuple(graph.at(n).keys()) for n in range(graph.size()) if graph.at(n).dim() == 1]


def _gpr_schedule(synth, motion, estimator, *, every_s=1.0, window_s=1.0, delay_s=2.5, scale=1.0, sigma=0.01,
                  noise_mps=0.0):
    """A `before_sample` hook delivering mean-speed GPR observations (plus white noise of std
    `noise_mps`) `delay_s` after each window's end; returns (hook, list of delivered (t_start, t_end))."""
    rng = np.random.default_rng(11)
    n_every, n_window, n_delay = (
        int(round(x * S_NS / synth.IMU_DT_NS)) for x in (every_s, window_s, delay_s)
    )
    delivered = []

    def hook(i: int) -> None:
        start = i - n_delay - n_window
        if start >= 2 * n_window and start % n_every == 0 and start + n_window < len(motion.t_ns):
            end = start + n_window
            v = scale * float(np.mean(motion.speed_mps[start:end])) + noise_mps * rng.normal()
            t_start, t_end = int(motion.t_ns[start]), int(motion.t_ns[end])
            if estimator.add_gpr(t_start, t_end, v, sigma**2):
                delivered.append((t_start, t_end))

    return hook, delivered


# ------------------------------------------------------------------------------ tracking


@pytest.mark.parametrize("name", ["straight", "turn", "stop"])
def test_the_estimate_tracks_a_noise_free_motion_to_under_a_centimetre_for_60_s(synth, motions, name):
    motion = motions[name]
    # The graph alone: the wheel's scale calibration against the IMU integrates the forward force as a scalar,
    # which the synthesizer's discrete turns (each 5 ms step a chord) leave about 1e-4 m/s^2 short (next test).
    estimator = FusionEstimator(FusionConfig(wheel_scale_from_imu=False))
    updates = list(synth.feed(estimator, motion))
    assert len(updates) >= 590
    assert synth.max_position_error_m(motion, updates) < 0.01
    history = estimator.history()
    origin = updates[0][0]
    assert len(history.t_ns) == estimator.counters["keyframes"] and np.all(np.diff(history.t_ns) > 0)
    errors = [np.linalg.norm(p - motion.relative_position(motion.index_of(int(t)), origin))
              for t, p in zip(history.t_ns, history.p_odom_m, strict=True)]
    assert max(errors) < 0.01
    assert estimator.counters["resets"] == 0


@pytest.mark.parametrize("name", ["straight", "turn", "stop"])
def test_on_a_noise_free_motion_the_imu_calibration_leaves_the_wheels_scale_within_0_1_percent_of_one(
    synth, motions, name,
):
    estimator = FusionEstimator()
    updates = list(synth.feed(estimator, motions[name]))
    assert estimator.wheel_scale[0] == pytest.approx(1.0, abs=1e-3)  # the turn: 0.9994
    assert synth.max_position_error_m(motions[name], updates) < 0.02


def test_the_velocities_and_rates_match_the_truth(synth, motions):
    motion = motions["turn"]
    updates = list(synth.feed(FusionEstimator(), motion))
    i, last = updates[-1]
    np.testing.assert_allclose(last.estimate.v_body_mps, [motion.speed_mps[i], 0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(last.estimate.omega_body_radps, motion.gyro_radps[i], atol=1e-3)
    yaw = np.arctan2(motion.R_odom_body[i][1, 0], motion.R_odom_body[i][0, 0])
    q = last.estimate.quat_xyzw
    assert abs(2 * np.arctan2(q[2], q[3]) - yaw) < 1e-3


def test_imu_rate_predictions_between_updates_track_the_truth_with_increasing_stamps(synth, motions):
    motion = synth.synthesize(synth.TURN[:4])
    estimator = FusionEstimator()
    stamps, errors, origin = [], [], None
    for i in range(len(motion.t_ns)):
        t = int(motion.t_ns[i])
        if i % 4 == 0:
            estimator.add_wheel(t, float(motion.speed_mps[i]), 1e-4)
        update = estimator.add_imu(t, motion.accel_mps2[i], motion.gyro_radps[i])
        estimate = update.estimate if update is not None else estimator.propagated()
        if estimate is None:
            continue
        origin = i if origin is None else origin
        stamps.append(estimate.t_ns)
        errors.append(np.linalg.norm(estimate.p_odom_m - motion.relative_position(i, origin)))
    assert len(stamps) > 0.9 * len(motion.t_ns)
    assert np.all(np.diff(stamps) > 0)
    assert max(errors) < 0.01


# -------------------------------------------------------------- published before the solve


def _noisy(synth, seed: int):
    motion = synth.synthesize([(1.0, 0.0, 0.0), (2.0, 0.5, 0.1), (3.0, 0.0, -0.3), (2.0, -0.25, 0.0)])
    return synth.noisy(motion, seed, accel_sigma=0.05, gyro_sigma=0.01)


def test_publishing_before_the_solve_changes_what_is_published_and_nothing_that_is_solved(synth):
    motion = _noisy(synth, seed=7)
    runs = {}
    for before in (True, False):
        estimator = FusionEstimator(FusionConfig(odom_publish_before_solve=before))
        runs[before] = (list(synth.feed(estimator, motion)), estimator.history(), estimator.counters)
    (early, history_early, counters_early), (late, history_late, counters_late) = runs[True], runs[False]
    np.testing.assert_array_equal(history_early.t_ns, history_late.t_ns)
    np.testing.assert_array_equal(history_early.p_odom_m, history_late.p_odom_m)
    np.testing.assert_array_equal(history_early.quat_xyzw, history_late.quat_xyzw)
    assert counters_early == counters_late

    def solved(u):  # noqa: ANN001, ANN202 - what the keyframe's update did, less its time
        return u.estimate.t_ns, u.stats.keyframe_index, u.stats.reason, u.stats.factors_added, u.stats.wheel_samples

    assert [solved(u) for _, u in early] == [solved(u) for _, u in late]
    # the first keyframe is solved before it is published; every later one is the IMU's prediction
    assert not early[0][1].estimate.propagated and all(u.estimate.propagated for _, u in early[1:])
    assert not any(u.estimate.propagated for _, u in late)
    gaps = [np.linalg.norm(a.estimate.p_odom_m - b.estimate.p_odom_m)
            for (_, a), (_, b) in zip(early, late, strict=True)]
    assert 0.0 < max(gaps) < 0.01  # a tenth of a second of IMU from the last solved keyframe
    assert synth.max_position_error_m(motion, early) < 1.25 * synth.max_position_error_m(motion, late) + 0.005


def test_a_keyframe_left_pending_is_solved_by_the_next_input_as_if_the_caller_had_solved_it(synth):
    motion = _noisy(synth, seed=3)
    solved_by_caller = FusionEstimator()
    list(synth.feed(solved_by_caller, motion))
    left_pending = FusionEstimator()
    pending = 0
    for i in range(len(motion.t_ns)):
        t = int(motion.t_ns[i])
        if i % 4 == 0:
            left_pending.add_wheel(t, float(motion.speed_mps[i]), 1e-4)
        update = left_pending.add_imu(t, motion.accel_mps2[i], motion.gyro_radps[i])
        pending += update is not None and update.pending
    assert pending > 10
    np.testing.assert_array_equal(solved_by_caller.history().p_odom_m, left_pending.history().p_odom_m)
    assert solved_by_caller.counters == left_pending.counters
    assert left_pending.solve_pending() is None  # history() solved the last one


# ----------------------------------------------------------------- incremental vs batch


def test_the_incremental_result_equals_a_batch_levenberg_marquardt_solve_of_the_same_factors(synth):
    noisy = synth.noisy(synth.synthesize([(1.0, 0.0, 0.0), (2.0, 0.5, 0.1), (3.0, 0.0, -0.3)]))
    config = FusionConfig(
        smoother_lag_s=60.0, relinearize=True, relinearize_rotation_rad=0.0, relinearize_translation_m=0.0,
        relinearize_velocity_mps=0.0, relinearize_bias=0.0, wildfire_threshold=0.0,
    )
    estimator = FusionEstimator(config, record_graph=True)
    hook, delivered = _gpr_schedule(synth, noisy, estimator, every_s=0.5, delay_s=0.5)
    list(synth.feed(estimator, noisy, before_sample=hook))
    assert len(_gpr_factors(estimator)) >= 3 and len(delivered) >= 3
    for _ in range(10):  # converge the last Gauss-Newton steps
        estimator.smoother.update()
    incremental = estimator.smoother.calculateEstimate()

    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-14)
    params.setAbsoluteErrorTol(1e-14)
    params.setMaxIterations(200)
    batch = gtsam.LevenbergMarquardtOptimizer(
        estimator.recorded_factors, estimator.recorded_values, params
    ).optimize()

    assert incremental.size() == batch.size() == estimator.recorded_values.size()
    worst = 0.0
    for k in range(estimator.counters["keyframes"]):
        dx = batch.atPose3(X(k)).localCoordinates(incremental.atPose3(X(k)))
        dv = incremental.atVector(V(k)) - batch.atVector(V(k))
        db = incremental.atConstantBias(B(k)).vector() - batch.atConstantBias(B(k)).vector()
        worst = max(worst, np.abs(dx).max(), np.abs(dv).max(), np.abs(db).max())
    assert worst < 1e-6


# ------------------------------------------------------------------------------ GPR


@pytest.mark.parametrize("delay_s", [2.5, -0.55], ids=["late", "before_its_midpoint"])
def test_a_gpr_observation_constrains_the_interval_holding_its_midpoint_and_no_other(synth, delay_s):
    motion = synth.synthesize(SHORT)
    estimator = FusionEstimator(record_graph=True)
    hook, delivered = _gpr_schedule(synth, motion, estimator, delay_s=delay_s)
    updates = list(synth.feed(estimator, motion, before_sample=hook))
    keyframe_stamps = {u.stats.keyframe_index: u.stats.t_ns for _, u in updates}
    factors = _gpr_factors(estimator)
    assert len(factors) == len(delivered) == estimator.counters["gpr_used"] >= 10
    for (t_start, t_end), keys in zip(delivered, factors, strict=True):
        t_mid = (t_start + t_end) // 2
        pose_keys = [gtsam.Symbol(k).index() for k in keys if gtsam.Symbol(k).chr() == ord("x")]
        a, b = pose_keys if len(pose_keys) == 2 else (pose_keys[0] - 1, pose_keys[0])
        assert keyframe_stamps[a] < t_mid <= keyframe_stamps[b]
        assert b == a + 1


def test_an_observation_arriving_after_its_keyframes_left_the_window_is_counted_too_late(synth):
    motion = synth.synthesize(SHORT)
    estimator = FusionEstimator(FusionConfig(smoother_lag_s=3.0, max_keyframe_gap_s=1.0), record_graph=True)
    hook, delivered = _gpr_schedule(synth, motion, estimator, delay_s=4.0)
    list(synth.feed(estimator, motion, before_sample=hook))
    assert len(delivered) >= 10
    assert estimator.counters["gpr_too_late"] == len(delivered)
    assert estimator.counters["gpr_used"] == 0 and _gpr_factors(estimator) == []


def test_gpr_corrects_a_wheel_scale_error_and_use_gpr_false_ignores_it(synth):
    motion = synth.synthesize([(1.0, 0.0, 0.0), (2.0, 0.5, 0.0), (37.0, 0.0, 0.05)])
    results = {}
    for use_gpr in (True, False):
        estimator = FusionEstimator(FusionConfig(use_gpr=use_gpr), record_graph=True)
        hook, _ = _gpr_schedule(synth, motion, estimator, sigma=0.01)
        # a wheel less certain than the GPR (0.1 m/s per keyframe vs 0.01 m/s per second)
        updates = list(
            synth.feed(estimator, motion, wheel_scale=1.05, wheel_variance=0.1**2, before_sample=hook)
        )
        i, last = updates[-1]
        results[use_gpr] = np.linalg.norm(last.estimate.p_odom_m - motion.relative_position(i, updates[0][0]))
        if not use_gpr:
            assert _gpr_factors(estimator) == []
            assert estimator.counters["gpr_disabled"] == estimator.counters["gpr_accepted"] > 30
    assert results[False] > 1.0  # 5 % of ~37 m
    assert results[True] < 0.25 * results[False]


def test_the_wheel_scale_calibrated_against_noisy_gpr_removes_the_wheels_radius_error(synth):
    motion = synth.synthesize([(1.0, 0.0, 0.0), (2.0, 0.5, 0.0), (57.0, 0.0, 0.05)])
    results = {}
    for scale_state in (True, False):
        # GPR's scale is exact here: no shared GPR scale error to leave room for; a prior wide enough for the
        # 4 % error to be learnt within the run's first seconds
        estimator = FusionEstimator(FusionConfig(wheel_scale_state=scale_state, wheel_scale_gpr_bias_sigma=0.0,
                                                 wheel_scale_prior_sigma=0.05, wheel_scale_from_imu=False))
        hook, _ = _gpr_schedule(synth, motion, estimator, every_s=0.5, window_s=0.5, delay_s=0.5, sigma=0.1,
                                noise_mps=0.1)
        # a trusted wheel (its 0.01 m/s floor per keyframe) reading 4 % short: no GPR factor outvotes it
        updates = list(synth.feed(estimator, motion, wheel_scale=1 / 1.04, before_sample=hook))
        i, last = updates[-1]
        results[scale_state] = np.linalg.norm(last.estimate.p_odom_m - motion.relative_position(i, updates[0][0]))
        scale, sigma = estimator.wheel_scale
        if scale_state:
            assert scale == pytest.approx(1.04, abs=3 * sigma) and sigma < 0.01
            assert last.estimate.wheel_scale == scale
        else:
            assert (scale, last.estimate.wheel_scale) == (1.0, 1.0)
    assert results[False] > 1.5  # 4 % of ~57 m
    assert results[True] < 0.3 * results[False]  # what is left: the seconds s takes to learn the error


def test_without_gpr_and_the_imu_calibration_the_wheel_scale_stays_one_and_the_wheel_is_taken_as_read(synth):
    motion = synth.synthesize(SHORT)
    estimator = FusionEstimator(FusionConfig(use_gpr=False, wheel_scale_from_imu=False))
    hook, _ = _gpr_schedule(synth, motion, estimator, scale=1.04)
    updates = list(synth.feed(estimator, motion, wheel_scale=1 / 1.04, before_sample=hook))
    assert estimator.counters["gpr_disabled"] > 5
    assert estimator.wheel_scale == (1.0, FusionConfig().wheel_scale_prior_sigma)
    assert all(u.estimate.wheel_scale == 1.0 for _, u in updates)
    i, last = updates[-1]
    assert last.estimate.v_body_mps[0] == pytest.approx(motion.speed_mps[i] / 1.04, abs=0.01)


# -------------------------------------------------------------------------- trigger


def test_a_keyframe_comes_every_n_imu_samples(synth):
    motion = synth.synthesize(synth.STRAIGHT[:2])
    estimator = FusionEstimator(FusionConfig(keyframe_imu_samples=10, init_imu_samples=50, init_max_imu_samples=50))
    updates = list(synth.feed(estimator, motion))
    indices = [i for i, _ in updates]
    assert indices[0] == 49
    assert set(np.diff(indices)) == {10}
    assert {u.stats.reason for _, u in updates[1:]} == {"imu_count"}


def test_the_start_up_window_grows_while_the_wheel_stands_and_ends_at_its_last_standstill_reading(synth):
    motion = synth.synthesize(synth.STRAIGHT[:2])  # 1 s standing (200 samples), then accelerating
    estimator = FusionEstimator(FusionConfig(keyframe_imu_samples=10, init_imu_samples=50))
    updates = list(synth.feed(estimator, motion))  # a wheel reading every 4th sample, before its IMU
    first_index, first = updates[0]
    assert first_index == 204  # the first wheel reading of motion closes the window ...
    assert first.estimate.t_ns == motion.t_ns[200]  # ... which ends at the last standstill reading
    assert first.stats.imu_samples == 201
    # the samples after it are the first interval's: the next keyframe is 10 samples after 200
    assert updates[1][0] == 210


def test_without_a_wheel_encoder_the_start_up_window_has_its_minimum_length(synth):
    motion = synth.synthesize(synth.STRAIGHT[:2])
    estimator = FusionEstimator(FusionConfig(keyframe_imu_samples=10, init_imu_samples=50))
    updates = list(synth.feed(estimator, motion, wheel_every=0))
    assert updates[0][0] == 49


def test_the_start_up_window_stops_growing_at_its_maximum(synth):
    motion = synth.synthesize([(5.0, 0.0, 0.0)])
    estimator = FusionEstimator(FusionConfig(keyframe_imu_samples=10, init_imu_samples=50, init_max_imu_samples=300))
    updates = list(synth.feed(estimator, motion))
    assert updates[0][0] == 299


@pytest.mark.parametrize("stationary", [True, False])
def test_a_standstill_measures_a_gyro_bias_that_moved_since_the_start(synth, motions, stationary):
    from dataclasses import replace

    motion = motions["stop"]  # stands 20-30 s
    gyro = motion.gyro_radps.copy()
    gyro[motion.t_ns >= motion.t_ns[0] + 10 * S_NS, 2] += 2e-3  # the yaw-rate bias steps at 10 s
    estimator = FusionEstimator(FusionConfig(stationary_gyro_bias=stationary))
    updates = list(synth.feed(estimator, replace(motion, gyro_radps=gyro)))
    end_of_stop = [u for i, u in updates if i < motion.index_of(motion.t_ns[0] + 30 * S_NS)][-1]
    error_radps = abs(end_of_stop.estimate.gyro_bias_radps[2] - 2e-3)
    if stationary:
        assert error_radps < 2e-4
        assert estimator.counters["stationary_updates"] > 50 and estimator.counters["stationary_skipped_rate"] == 0
    else:
        assert error_radps > 1e-3 and estimator.counters["stationary_updates"] == 0


def test_turning_in_place_is_not_taken_for_a_standstill(synth):
    motion = synth.synthesize([(2.0, 0.0, 0.0), (5.0, 0.0, 0.3), (1.0, 0.0, 0.0)])  # the wheel reads 0 throughout
    estimator = FusionEstimator()
    updates = list(synth.feed(estimator, motion))
    first = updates[0][1]
    assert first.stats.imu_samples < 410  # the start-up window closed when the turn began, not at its maximum
    assert estimator.counters["stationary_skipped_rate"] > 20
    # the window's last samples, before its rate check fired, already turn: ~3 of 400 at 0.3 rad/s
    assert abs(updates[-1][1].estimate.gyro_bias_radps[2]) < 2e-3


def test_the_timer_makes_keyframes_through_an_imu_dropout_and_tracking_survives_it(synth, motions):
    motion = motions["straight"]
    mask = np.ones(len(motion.t_ns), dtype=bool)
    mask[4000:4200] = False  # 1 s without IMU at cruise speed
    estimator = FusionEstimator(FusionConfig(keyframe_timer_interval_s=0.15))
    updates = list(synth.feed(estimator, motion, imu_mask=mask, tick_every=1))
    timer = [(i, u) for i, u in updates if u.stats.reason == "timer"]
    # the dropout and, once, the interval where the IMU came back before N samples were in
    assert len(timer) >= 6 and all(4000 <= i < 4200 + 30 for i, _ in timer)
    assert all(u.stats.imu_gap for _, u in timer)
    assert estimator.counters["keyframes_timer"] == len(timer)
    assert np.all(np.diff([u.estimate.t_ns for _, u in updates]) > 0)
    assert synth.max_position_error_m(motion, updates) < 0.01


# ------------------------------------------------------------------ inputs and resets


def test_bad_inputs_are_rejected_and_counted_without_a_reset(synth):
    motion = synth.synthesize(synth.STRAIGHT[:2])
    estimator = FusionEstimator()
    list(synth.feed(estimator, motion))
    t = int(motion.t_ns[-1])
    assert estimator.add_imu(t + 5, np.array([np.nan, 0.0, 9.8]), np.zeros(3)) is None
    assert estimator.add_imu(t + 5, np.array([0.0, 0.0, 1e4]), np.zeros(3)) is None
    assert estimator.add_imu(t, motion.accel_mps2[-1], np.zeros(3)) is None  # duplicate stamp
    assert estimator.add_imu(t - S_NS // 2, motion.accel_mps2[-1], np.zeros(3)) is None  # 0.5 s back
    assert not estimator.add_wheel(t + 5, 1.0, -1.0)  # ROS "unknown" covariance
    assert not estimator.add_wheel(t + 5, float("inf"), 1e-4)
    assert not estimator.add_gpr(t, t - 1, 1.0, 1e-4)  # reversed window
    assert estimator.add_gpr(t - S_NS, t - S_NS, 1.0, 1e-4)  # an instant (only a midpoint stamp): fine
    assert not estimator.add_gpr(t - S_NS, t, 1.0, 0.0)
    c = estimator.counters
    assert (c["imu_rejected_nonfinite"], c["imu_rejected_range"], c["imu_rejected_duplicate"],
            c["imu_rejected_backwards"]) == (1, 1, 1, 1)
    assert (c["wheel_rejected_variance"], c["wheel_rejected_nonfinite"]) == (1, 1)
    assert (c["gpr_rejected_window"], c["gpr_rejected_variance"]) == (1, 1)
    assert c["resets"] == 0


def test_wrong_shapes_and_stamp_types_are_input_errors():
    estimator = FusionEstimator()
    with pytest.raises(FusionInputError, match="accel_mps2"):
        estimator.add_imu(0, np.zeros(2), np.zeros(3))
    with pytest.raises(FusionInputError, match="t_ns"):
        estimator.add_imu(0.5, np.zeros(3), np.zeros(3))


def test_a_stamp_jumping_back_like_a_bag_loop_restarts_the_graph_at_the_origin(synth):
    motion = synth.synthesize(SHORT)
    estimator = FusionEstimator()
    first = list(synth.feed(estimator, motion))
    second = list(synth.feed(estimator, motion))  # the bag plays again from its start
    assert estimator.counters["resets"] == 1
    assert "jumped back" in estimator.resets[0].reason
    assert synth.max_position_error_m(motion, second) < 0.01
    np.testing.assert_allclose(second[0][1].estimate.p_odom_m, np.zeros(3), atol=1e-6)
    assert len(estimator.history().t_ns) == len(second) < len(first) + len(second)


def test_a_gtsam_failure_resets_and_odom_continues_from_the_last_good_state(synth, motions, monkeypatch):
    motion = motions["straight"]
    estimator = FusionEstimator()
    working_update = gtsam.IncrementalFixedLagSmoother.update
    calls = {"n": 0}

    def update_failing_once(self, *args):
        calls["n"] += 1
        if calls["n"] == 300:
            raise RuntimeError("Indeterminant linear system detected (simulated)")
        return working_update(self, *args)

    monkeypatch.setattr(gtsam.IncrementalFixedLagSmoother, "update", update_failing_once)
    updates = list(synth.feed(estimator, motion))
    assert estimator.counters["resets"] == 1
    assert "gtsam RuntimeError" in estimator.resets[0].reason
    reset_at = estimator.resets[0].t_ns
    after = [(i, u) for i, u in updates if u.estimate.t_ns > reset_at]
    assert after and after[0][1].stats.reason == "init"
    origin = updates[0][0]
    errors = [np.linalg.norm(u.estimate.p_odom_m - motion.relative_position(i, origin)) for i, u in after]
    assert max(errors) < 0.05  # re-initialised at the last good keyframe carried forward


def test_an_absurd_state_resets_with_its_reason(synth):
    motion = synth.synthesize(SHORT)
    estimator = FusionEstimator(FusionConfig(sanity_max_speed_mps=0.5))
    list(synth.feed(estimator, motion))
    assert estimator.counters["resets"] >= 1
    assert estimator.resets[0].reason.startswith("absurd speed")


# ------------------------------------------------------------------------- covariance


def test_the_covariances_are_symmetric_psd_and_in_the_documented_order(synth):
    motion = synth.synthesize(synth.TURN[:4])
    estimator = FusionEstimator()
    updates = list(synth.feed(estimator, motion))
    checked = 0
    for _, update in updates[-30:]:
        for C in (update.estimate.pose_cov_ros, update.estimate.twist_cov_ros):
            assert np.all(np.isfinite(C))
            np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-15)
            assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()
        checked += 1
    last = updates[-1][1]
    k = last.stats.keyframe_index
    marginal = estimator.smoother.marginalCovariance(X(k))
    R = estimator.smoother.calculateEstimatePose3(X(k)).rotation().matrix()
    # keyframe k as solved (what was published at its stamp is its prediction, with keyframe k - 1's covariances)
    solved = estimator.last_estimate
    assert solved.t_ns == last.estimate.t_ns
    np.testing.assert_allclose(solved.pose_cov_ros, pose_cov_ros(marginal, R), rtol=1e-6, atol=1e-14)
    # yaw is unobservable from IMU + wheel: its variance is the prior's and grows with the gyro noise
    assert last.estimate.pose_cov_ros[5, 5] > updates[0][1].estimate.pose_cov_ros[5, 5]
    assert checked == 30
