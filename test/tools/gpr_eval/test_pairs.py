"""When the preproc node emits each pair, the odom node's direction, and the GPR observations."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_eval.errors import EvalError
from gpr_eval.pairs import NEVER, PairTable, emission_stamps, observations, online_directions, oracle_pairs
from gpr_preproc import PreprocConfig, StreamingPreprocessor, make_pairs

T0_NS = 1_600_000_000 * 10**9
STEP_NS = 50_000_000


def two_segments(n0: int = 146, n1: int = 146, gap_s: float = 0.3, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Random traces at 20 Hz, one trace missing (no gap), then a gap of ``gap_s`` (a new segment)."""
    t = np.arange(n0 + n1 + 1, dtype=np.int64) * STEP_NS
    t = np.delete(t, 40)  # a lost trace: a 0.1 s step stays inside the segment
    t[n0:] += int(gap_s * 1e9)
    counts = np.random.default_rng(seed).integers(-3000, 3000, (t.size, 201)).astype(np.int16)
    return T0_NS + t, counts


def test_emission_stamps_are_the_traces_whose_push_emits_each_pair_in_the_streaming_preprocessor():
    cfg = PreprocConfig()
    t, counts = two_segments()
    stream = StreamingPreprocessor(cfg)
    pushed: dict[int, int] = {}
    for ti, c in zip(t.tolist(), counts, strict=True):
        for pair in stream.push(ti, c):
            pushed[pair.pair_index] = ti
    at_end = [p.pair_index for p in stream.flush()]
    emit = emission_stamps(t, cfg, end_ns=int(t[-1]))
    assert emit.size == len(make_pairs(t, counts, cfg)) == len(pushed) + len(at_end)
    for index, stamp in pushed.items():
        assert emit[index] == stamp
    assert at_end and all(emit[i] == NEVER for i in at_end)  # the clock stops with the bag: no idle flush
    assert int(t[146]) in pushed.values()  # the first trace after the gap finished segment 0


def test_after_the_last_trace_the_idle_flush_emits_the_segments_last_pairs_if_the_clock_gets_there():
    cfg = PreprocConfig()
    t, _ = two_segments()
    late = int(t[-1]) + cfg.gap_threshold_ns + 100_000_000
    emit = emission_stamps(t, cfg, end_ns=late, idle_check_s=0.1)
    assert emit[-1] == late
    assert (emit != NEVER).all()


def test_the_idle_flush_comes_before_the_trace_after_a_long_gap():
    cfg = PreprocConfig()
    t, _ = two_segments(gap_s=2.0)
    emit = emission_stamps(t, cfg, end_ns=int(t[-1]), idle_check_s=0.1)
    seg0_last = int(t[145])
    assert seg0_last + cfg.gap_threshold_ns + 100_000_000 in emit.tolist()


def test_directions_follow_the_wheel_and_are_zero_where_its_history_does_not_cover_the_interval():
    wheel_t = T0_NS + np.arange(1000, dtype=np.int64) * 20_000_000  # 20 s at 50 Hz
    wheel_v = np.where(np.arange(1000) < 500, 0.5, -0.5)
    t0 = T0_NS + np.array([2, 14, 18, 1], dtype=np.int64) * 10**9
    t1 = t0 + 400_000_000
    process = np.array([t1[0] + 10**9, t1[1] + 10**9, t1[2] - 10**8, T0_NS + 15 * 10**9], dtype=np.int64)
    d = online_directions(t0, t1, process, wheel_t, wheel_v, history_s=10.0)
    # forward; backward; not yet received up to t1; received, but older than the 10 s history
    np.testing.assert_array_equal(d, [1.0, -1.0, 0.0, 0.0])


def table(n: int) -> PairTable:
    t_prev = T0_NS + np.arange(n, dtype=np.int64) * 400_000_000
    return PairTable(
        pair_index=np.arange(n), t_prev_ns=t_prev, t_curr_ns=t_prev + 400_000_000,
        t_emit_ns=t_prev + 2_000_000_000, dist_m=np.full(n, 0.2), variance_m2=np.full(n, 1e-4),
        sign=np.ones(n), scores={}, salient={}, true_m=np.full(n, 0.2), wheel_m=np.full(n, 0.2),
        valid=np.ones(n, bool),
    )


def test_observations_are_speeds_over_the_pair_interval_arriving_after_the_latency():
    tab = table(4)
    tab.sign[1] = -1.0
    obs = observations(tab, np.ones(4, bool), latency_s=0.02)
    np.testing.assert_array_equal(obs.arrival_ns, tab.t_emit_ns + 20_000_000)
    np.testing.assert_allclose(obs.v_fwd_mps, [0.5, -0.5, 0.5, 0.5])
    np.testing.assert_allclose(obs.variance_m2ps2, 1e-4 / 0.4**2)
    np.testing.assert_array_equal(obs.t_start_ns, tab.t_prev_ns)


def test_pairs_never_emitted_unsigned_or_without_an_estimate_give_no_observation():
    tab = table(5)
    tab.t_emit_ns[0] = NEVER
    tab.sign[1] = 0.0
    tab.dist_m[2] = np.nan
    use = np.array([True, True, True, True, False])
    obs = observations(tab, use, latency_s=0.0)
    assert len(obs) == 1
    assert obs.t_start_ns[0] == tab.t_prev_ns[3]


def test_the_oracle_is_the_scaled_label_magnitude_with_its_noise_and_reported_variance():
    tab = table(4000)
    tab.true_m[::2] = -0.3  # backwards pairs: the oracle is unsigned, like the network
    tab.valid[3] = False
    tab.true_m[5] = np.nan
    exact = oracle_pairs(tab, bias=0.03, noise_m=0.0, seed=0, name="a")
    expected = np.abs(tab.true_m) * 1.03
    expected[3] = np.nan
    np.testing.assert_allclose(exact.dist_m, expected)
    np.testing.assert_allclose(exact.variance_m2, 1e-3**2)
    assert exact.true_m is tab.true_m and exact.sign is tab.sign
    noisy = oracle_pairs(tab, bias=0.0, noise_m=0.05, seed=0, name="a")
    err = noisy.dist_m - np.abs(tab.true_m)
    ok = np.isfinite(err)
    assert ok.sum() == 3998 and abs(err[ok].mean()) < 0.005 and err[ok].std() == pytest.approx(0.05, rel=0.05)
    np.testing.assert_allclose(noisy.variance_m2, 0.05**2)
    again = oracle_pairs(tab, bias=0.0, noise_m=0.05, seed=0, name="a")
    other = oracle_pairs(tab, bias=0.0, noise_m=0.05, seed=0, name="b")
    np.testing.assert_array_equal(again.dist_m, noisy.dist_m)
    assert not np.allclose(other.dist_m[ok], noisy.dist_m[ok])


def test_a_calibrated_oracle_reports_its_bias_and_noise_as_variance_and_the_claimed_one_only_its_noise():
    tab = table(6)
    tab.true_m[:] = [0.0, 0.1, -0.2, 0.4, np.nan, 0.2]
    calibrated = oracle_pairs(tab, bias=0.05, noise_m=0.01, seed=0, name="a", variance="calibrated")
    expected = 0.01**2 + (0.05 * np.array([0.0, 0.1, 0.2, 0.4, 0.0, 0.2])) ** 2
    np.testing.assert_allclose(calibrated.variance_m2, expected)
    claimed = oracle_pairs(tab, bias=0.05, noise_m=0.01, seed=0, name="a")
    np.testing.assert_allclose(claimed.variance_m2, 0.01**2)
    np.testing.assert_array_equal(claimed.dist_m, calibrated.dist_m)
    exact = oracle_pairs(tab, bias=0.0, noise_m=0.0, seed=0, name="a", variance="calibrated")
    np.testing.assert_allclose(exact.variance_m2, 1e-3**2)  # the floor
    with pytest.raises(EvalError, match="oracle variance must be one of"):
        oracle_pairs(tab, bias=0.0, noise_m=0.0, seed=0, name="a", variance="honest")


def test_signed_displacement_falls_back_to_the_encoders_sign_where_the_node_had_none():
    tab = table(3)
    tab.sign[:] = [1.0, 0.0, -1.0]
    tab.wheel_m[:] = [0.2, -0.2, 0.2]
    np.testing.assert_allclose(tab.signed_m, [0.2, -0.2, -0.2])


@pytest.mark.parametrize("n0", [140, 146, 150])
def test_every_pair_gets_an_emission_stamp_whatever_the_segment_length(n0: int):
    cfg = PreprocConfig()
    t, counts = two_segments(n0=n0, n1=100)
    assert emission_stamps(t, cfg, end_ns=int(t[-1])).size == len(make_pairs(t, counts, cfg))
