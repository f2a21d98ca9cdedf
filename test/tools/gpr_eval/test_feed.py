"""The fusion node's view of a replay: message order, /clock, the keyframe timer, GPR arrivals."""

from __future__ import annotations

import numpy as np

from gpr_eval.config import EvalConfig
from gpr_eval.feed import GprObservations, SensorStreams, run_fusion
from gpr_fusion import FusionConfig

T0_NS = 1_600_000_000 * 10**9
#: the cart below never moves: the start-up window stays at its minimum instead of growing while the wheel stands
IMU_WE = FusionConfig(use_gpr=False, init_max_imu_samples=200)
WITH_GPR = FusionConfig(use_gpr=True, init_max_imu_samples=200)


def standing_cart(duration_s: float = 6.0, *, imu_gap_s: tuple[float, float] | None = None) -> SensorStreams:
    """A cart at rest: IMU reads +g on z (200 Hz), the wheel 0 m/s (50 Hz), traces at 20 Hz."""
    imu_t = T0_NS + np.arange(int(duration_s * 200), dtype=np.int64) * 5_000_000
    if imu_gap_s is not None:
        rel = (imu_t - T0_NS) * 1e-9
        imu_t = imu_t[(rel < imu_gap_s[0]) | (rel >= imu_gap_s[1])]
    n = imu_t.size
    wheel_t = T0_NS + 1_000_000 + np.arange(int(duration_s * 50), dtype=np.int64) * 20_000_000
    return SensorStreams(
        imu_t_ns=imu_t, accel_mps2=np.tile([0.0, 0.0, 9.80665], (n, 1)), gyro_radps=np.zeros((n, 3)),
        wheel_t_ns=wheel_t, wheel_v_mps=np.zeros(wheel_t.size), wheel_var_m2ps2=np.full(wheel_t.size, 4e-4),
        trace_t_ns=T0_NS + 2_000_000 + np.arange(int(duration_s * 20), dtype=np.int64) * 50_000_000,
        ground_truth_t_ns=np.zeros(0, np.int64),
    )


def test_with_a_steady_imu_every_keyframe_comes_from_the_imu_count_and_is_published_once():
    run = run_fusion(standing_cart(), None, IMU_WE)
    assert run.counters["keyframes_timer"] == 0
    assert run.causal_t_ns.size == run.counters["keyframes"]
    assert (np.diff(run.causal_t_ns) > 0).all()
    assert np.abs(run.causal_p_m).max() < 0.01  # it stands still


def test_during_an_imu_gap_the_timer_on_the_replayed_clock_makes_keyframes():
    run = run_fusion(standing_cart(imu_gap_s=(3.0, 3.6)), None, IMU_WE)
    assert run.counters["keyframes_timer"] >= 1
    t = (run.causal_t_ns - T0_NS) * 1e-9
    inside = t[(t > 3.0) & (t < 3.6)]
    assert inside.size >= 1  # a keyframe inside the gap, on a clock driven by the other topics
    assert run.resets == []


def test_the_timer_checks_follow_the_configured_period():
    streams = standing_cart(imu_gap_s=(3.0, 3.6))
    slow = run_fusion(streams, None, IMU_WE, EvalConfig(fusion_timer_period_s=0.2))
    fast = run_fusion(streams, None, IMU_WE, EvalConfig(fusion_timer_period_s=0.02))
    t_slow = slow.causal_t_ns[(slow.causal_t_ns > T0_NS + 3 * 10**9) & (slow.causal_t_ns < T0_NS + 36 * 10**8)]
    assert t_slow.size >= 1 and ((t_slow - T0_NS) % 200_000_000 < 20_000_000).all()  # on (or just after) the grid
    assert fast.counters["keyframes_timer"] >= slow.counters["keyframes_timer"]


def test_gpr_observations_reach_the_estimator_and_are_used_when_their_keyframes_exist():
    streams = standing_cart(14.0)  # longer than the smoother's lag: GPR factors may wait for marginalisation
    mids = T0_NS + np.arange(3, 7, dtype=np.int64) * 10**9
    gpr = GprObservations(arrival_ns=mids + 2 * 10**9, t_start_ns=mids - 200_000_000, t_end_ns=mids + 200_000_000,
                          v_fwd_mps=np.zeros(4), variance_m2ps2=np.full(4, 1e-3))
    run = run_fusion(streams, gpr, WITH_GPR)
    assert run.gpr_fed == 4
    assert run.counters["gpr_accepted"] == 4
    assert run.counters["gpr_used"] == 4


def test_the_same_streams_give_the_same_trajectory_twice():
    streams = standing_cart(imu_gap_s=(2.0, 2.4))
    a = run_fusion(streams, None, IMU_WE)
    b = run_fusion(streams, None, IMU_WE)
    np.testing.assert_array_equal(a.causal_t_ns, b.causal_t_ns)
    np.testing.assert_array_equal(a.final.p_odom_m, b.final.p_odom_m)


def test_a_keyframe_whose_solve_fails_after_its_prediction_was_published_keeps_that_prediction(monkeypatch):
    import gtsam

    working_update = gtsam.IncrementalFixedLagSmoother.update
    calls = {"n": 0}

    def update_failing_once(self, *args):  # noqa: ANN001, ANN202
        calls["n"] += 1
        if calls["n"] == 20:
            raise RuntimeError("Indeterminant linear system detected (simulated)")
        return working_update(self, *args)

    monkeypatch.setattr(gtsam.IncrementalFixedLagSmoother, "update", update_failing_once)
    run = run_fusion(standing_cart(), None, IMU_WE)
    assert run.counters["resets"] == 1
    failed = np.isnan(run.update_ms)
    assert failed.sum() == 1 and np.isfinite(run.causal_p_m[failed]).all()
    assert run.causal_t_ns.size == run.update_ms.size and (np.diff(run.causal_t_ns) > 0).all()
