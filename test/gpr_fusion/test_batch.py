"""The batch solve of a whole run against gtsam's own optimizer and against the fixed-lag smoother."""

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X

from gpr_fusion import FusionConfig, FusionEstimator
from gpr_fusion.batch import batch_trajectory, levenberg_marquardt


def _recorded_run(synth, motion, config=None):
    estimator = FusionEstimator(config, record_graph=True)
    list(synth.feed(estimator, motion))
    return estimator


def test_the_python_levenberg_marquardt_reaches_gtsams_optimum_from_the_same_start(synth):
    motion = synth.noisy(synth.synthesize([(1.0, 0.0, 0.0), (2.0, 0.5, 0.1), (5.0, 0.0, -0.3)]))
    estimator = _recorded_run(synth, motion)
    factors, initial = estimator.recorded_factors, estimator.recorded_estimate()
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-12)
    params.setAbsoluteErrorTol(0.0)
    reference = gtsam.LevenbergMarquardtOptimizer(factors, initial, params).optimize()
    ours, iterations = levenberg_marquardt(factors, initial, relative_error_tol=1e-12)
    assert iterations >= 1
    assert factors.error(ours) == pytest.approx(factors.error(reference), rel=1e-6)
    for index, _ in estimator.recorded_keyframes:
        dx = reference.atPose3(X(index)).localCoordinates(ours.atPose3(X(index)))
        assert np.abs(dx).max() < 1e-5


def test_inside_the_window_the_fixed_lag_smoother_agrees_with_the_batch_solve_of_a_60_s_run(synth, motions):
    motion = synth.noisy(motions["turn"])
    estimator = _recorded_run(synth, motion)
    batch = batch_trajectory(estimator)
    assert batch.failure == "" and batch.error_final <= batch.error_initial
    history = estimator.history()
    assert np.array_equal(batch.history.t_ns, history.t_ns)  # every keyframe, none lost
    window = np.isin(history.t_ns, estimator.window_stamps_ns)
    assert window.sum() >= 60
    dp = np.linalg.norm(batch.history.p_odom_m[window] - history.p_odom_m[window], axis=1)
    yaw = [gtsam.Rot3.Quaternion(q[3], *q[:3]).yaw() for q in history.quat_xyzw[window]]
    yaw_batch = [gtsam.Rot3.Quaternion(q[3], *q[:3]).yaw() for q in batch.history.quat_xyzw[window]]
    dyaw = np.degrees(np.abs(np.angle(np.exp(1j * (np.array(yaw) - np.array(yaw_batch))))))
    assert dp.max() < 0.02
    assert dyaw.max() < 0.2


def test_a_run_with_nothing_recorded_gives_the_online_history():
    estimator = FusionEstimator(FusionConfig(), record_graph=True)
    result = batch_trajectory(estimator)
    assert result.history.t_ns.size == 0 and result.iterations == 0
