"""Batch preprocessing: the chain on a segment, windows, stamps, pairs and gaps."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_preproc import chain, filters
from gpr_preproc.bscan import make_pairs, preprocess_traces, window_stamp_ns
from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import MalformedTraceError, PreprocError

STEPS = ("background", "dewow", "butter", "fir", "zero_time", "sec", "wavelet", "gauss")
ALL_OFF = {f"{step}_enabled": False for step in STEPS}


def test_preprocess_traces_returns_float32_traces_of_the_input_shape(make_sequence):
    _, counts = make_sequence(40)
    out = preprocess_traces(counts, PreprocConfig())
    assert out.shape == (40, 201)
    assert out.dtype == np.float32
    assert np.isfinite(out).all()


def test_with_every_step_switched_off_the_chain_only_converts_counts_to_millivolts(make_sequence):
    _, counts = make_sequence(12)
    out = preprocess_traces(counts, PreprocConfig(**ALL_OFF))
    np.testing.assert_allclose(out, counts / 32767 * 50.0, rtol=1e-6)


@pytest.mark.parametrize("step", ["dewow", "butter", "fir", "zero_time", "sec", "wavelet", "gauss"])
def test_switching_one_step_off_changes_the_output(make_sequence, step):
    _, counts = make_sequence(20)
    on = preprocess_traces(counts, PreprocConfig())
    off = preprocess_traces(counts, PreprocConfig(**{f"{step}_enabled": False}))
    assert not np.allclose(on, off)


def test_the_linear_front_matrix_equals_applying_dewow_butterworth_and_fir_in_turn(make_sequence):
    cfg = PreprocConfig()
    _, counts = make_sequence(10)
    stepwise = chain.linear_front_steps(filters.counts_to_mv(counts), cfg)
    matrix = chain.linear_front_matrix(cfg)
    np.testing.assert_allclose(counts @ matrix, stepwise, atol=1e-12 * np.abs(stepwise).max())


def test_the_batch_chain_is_the_documented_order_of_steps(make_sequence):
    cfg = PreprocConfig(background_enabled=True, background_traces=9)
    _, counts = make_sequence(30)
    x = filters.counts_to_mv(counts)
    x = filters.dewow(x, degree=3)
    x = filters.butterworth(x, filters.butter_sos(4, "bandpass", 100.0, 1200.0, 5e9))
    x = filters.fir_forward_backward(x, filters.fir_bandpass_taps(101, 200.0, 850.0, 5e9, "triang"))
    x = filters.zero_time(x, target_sample=10)
    x = filters.remove_background(x, n_traces=9)
    x = filters.sec_gain(x, a=0.03, b=0.7, threshold_sample=80)
    x = filters.wavelet_denoise(x, wavelet="db4", level=3)
    x = filters.gaussian_along_track(x, sigma_traces=1.0, truncate=3.0)
    np.testing.assert_allclose(preprocess_traces(counts, cfg), x, rtol=1e-5, atol=1e-5 * np.abs(x).max())


def test_window_stamp_is_the_time_of_the_centre_trace():
    assert window_stamp_ns(np.array([10, 20, 30, 45, 50])) == 30
    assert window_stamp_ns(np.array([10, 20, 31, 50])) == 25  # even W: midpoint of the two centre traces
    assert window_stamp_ns(np.array([7])) == 7


def _regular_stamps(n: int, *, t0_ns: int = 10**18, dt_ns: int = 50_000_000) -> np.ndarray:
    return t0_ns + dt_ns * np.arange(n, dtype=np.int64)


def test_pairs_have_the_known_count_stamps_indices_and_geometry(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    _, counts = make_sequence(41)
    t = _regular_stamps(41)
    pairs = make_pairs(t, counts, cfg)
    # windows start at 0, 4, ..., 32 (33 + 8 > 41): 9 windows, 8 pairs
    assert [p.pair_index for p in pairs] == list(range(8))
    for m, p in enumerate(pairs, start=1):
        assert p.t_curr_ns == t[0] + int((m * 4 + 3.5) * 50_000_000)
        assert p.t_prev_ns == p.t_curr_ns - 4 * 50_000_000
        assert p.prev.shape == p.curr.shape == (201, 8)
        assert p.prev.dtype == np.float32 and p.curr.flags.c_contiguous
        assert p.trace_interval_s == pytest.approx(0.05)
        assert p.dt_s == pytest.approx(0.2)
        assert p.segment == 0


def test_windows_are_the_processed_traces_with_depth_down_the_rows(make_sequence):
    cfg = PreprocConfig(window_traces=6, pair_step_traces=3)
    t, counts = make_sequence(30)
    processed = preprocess_traces(counts, cfg)
    pairs = make_pairs(t, counts, cfg)
    for m, p in enumerate(pairs, start=1):
        np.testing.assert_array_equal(p.curr, processed[3 * m : 3 * m + 6].T)
        np.testing.assert_array_equal(p.prev, processed[3 * m - 3 : 3 * m + 3].T)
    np.testing.assert_array_equal(pairs[0].prev[:, 3:], pairs[0].curr[:, :3])  # overlap when k < W


def test_a_gap_starts_a_new_segment_and_pair_indices_continue(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    t, counts = make_sequence(60, gaps=(30,))
    pairs = make_pairs(t, counts, cfg)
    # each segment of 30 traces: windows at 0..20 (6 windows) -> 5 pairs
    assert [p.segment for p in pairs] == [0] * 5 + [1] * 5
    assert [p.pair_index for p in pairs] == list(range(10))
    second = make_pairs(t[30:], counts[30:], cfg)
    for a, b in zip(pairs[5:], second, strict=True):
        np.testing.assert_array_equal(a.curr, b.curr)  # nothing glued across the gap
        assert a.t_curr_ns == b.t_curr_ns


def test_a_step_just_above_the_gap_threshold_is_a_gap_and_one_at_it_is_not(make_sequence):
    cfg = PreprocConfig(window_traces=4, pair_step_traces=2, gap_threshold_s=0.25)
    _, counts = make_sequence(20)
    t = _regular_stamps(20)
    t_at = t.copy()
    t_at[10:] += 250_000_000 - 50_000_000
    t_above = t_at.copy()
    t_above[10:] += 1
    assert {p.segment for p in make_pairs(t_at, counts, cfg)} == {0}
    assert {p.segment for p in make_pairs(t_above, counts, cfg)} == {0, 1}


def test_resample_rows_sets_the_window_height(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4, resample_rows=64)
    t, counts = make_sequence(20)
    pairs = make_pairs(t, counts, cfg)
    assert pairs[0].curr.shape == (64, 8)
    full = make_pairs(t, counts, cfg.replace(resample_rows=0))
    np.testing.assert_allclose(pairs[0].curr[[0, -1]], full[0].curr[[0, -1]], rtol=1e-6)


def test_a_sequence_shorter_than_two_windows_gives_no_pairs(make_sequence):
    t, counts = make_sequence(8 + 7)
    assert make_pairs(t, counts, PreprocConfig(window_traces=8, pair_step_traces=8)) == []


def test_make_pairs_rejects_a_non_finite_trace_naming_its_index(make_sequence):
    t, counts = make_sequence(20)
    bad = counts.astype(np.float64)
    bad[5, 7] = np.nan
    with pytest.raises(MalformedTraceError, match="trace 5: 1 non-finite sample") as info:
        make_pairs(t, bad, PreprocConfig(window_traces=4, pair_step_traces=2))
    assert info.value.reason == "non_finite"


def test_make_pairs_rejects_a_stamp_going_backwards_naming_its_index(make_sequence):
    t, counts = make_sequence(20)
    t = t.copy()
    t[5] = t[3]
    with pytest.raises(MalformedTraceError, match="trace 5: stamp") as info:
        make_pairs(t, counts, PreprocConfig(window_traces=4, pair_step_traces=2))
    assert info.value.reason == "stamp_backwards"


def test_make_pairs_rejects_arrays_of_the_wrong_shape_or_type(make_sequence):
    t, counts = make_sequence(10)
    cfg = PreprocConfig(window_traces=4, pair_step_traces=2)
    with pytest.raises(PreprocError, match="201"):
        preprocess_traces(counts[:, :200], cfg)
    with pytest.raises(PreprocError, match="N = 9"):
        make_pairs(t[:9], counts, cfg)
    with pytest.raises(PreprocError, match="int64"):
        make_pairs(t.astype(float), counts, cfg)
    with pytest.raises(MalformedTraceError, match="200 samples"):
        make_pairs(t, counts[:, :200], cfg)


def test_in_the_chain_zero_time_puts_every_airwave_peak_at_the_configured_sample(make_sequence):
    cfg = PreprocConfig(sec_enabled=False, wavelet_enabled=False, gauss_enabled=False, zero_time_sample=12,
                        zero_time_mode="trace", zero_time_pick="abs_peak")
    _, counts = make_sequence(30)  # airwave at 6 ns = sample 30
    out = preprocess_traces(counts, cfg)
    np.testing.assert_array_equal(np.argmax(np.abs(out[:, :60]), axis=1), 12)


def test_segment_zero_time_moves_every_trace_of_a_segment_by_one_shift(make_sequence):
    cfg = PreprocConfig(sec_enabled=False, wavelet_enabled=False, gauss_enabled=False, zero_time_sample=12)
    assert (cfg.zero_time_mode, cfg.zero_time_pick) == ("segment", "first_positive")  # the shipped defaults
    _, counts = make_sequence(40)
    linear = chain.front_linear(counts, cfg)
    jittered = linear.copy()
    jittered[5] = np.roll(linear[5], 1)  # one trace a sample late: trace mode would realign it, segment mode keeps it
    out = chain.front_chain(counts, cfg)
    shift = chain.segment_shift(linear, cfg)
    np.testing.assert_allclose(out[:, 40:150], linear[:, 40 - shift : 150 - shift])
    mean_peak = filters.first_lobe_sample(out[: cfg.zero_time_hold_traces].mean(axis=0), polarity=1)
    assert mean_peak == 12
    np.testing.assert_allclose(chain.zero_time(jittered, cfg, shift=shift)[5, 40:150],
                               np.roll(linear[5], 1)[40 - shift : 150 - shift])


@pytest.mark.parametrize("site", ["gates_g", "nsh_b", "nsh_h"])
def test_the_datasets_zero_time_puts_the_mean_traces_first_negative_lobe_at_row_0_and_the_gain_counts_from_it(
    tmp_path, site
):
    """The CMU-GPR utilities' convention: one shift per sequence, the mean trace's first negative air-wave
    lobe at row 0, then the SEC gain t^b exp(a t) with t in samples from that row, flat after the threshold."""
    from bag_convert.csv_io import read_sequence
    from gpr_sim import SimConfig, simulate_to

    seq = read_sequence(simulate_to(tmp_path, SimConfig(site=site, seed=77, duration_s=8.0)))
    dataset = {"zero_time_pick": "first_negative", "zero_time_sample": 0, "wavelet_enabled": False,
               "gauss_enabled": False}
    cfg = PreprocConfig.for_site(site, **dataset)
    no_gain = PreprocConfig.for_site(site, **dataset, sec_enabled=False)
    out, flat = preprocess_traces(seq.gpr.counts, cfg), preprocess_traces(seq.gpr.counts, no_gain)
    mean = flat[: cfg.zero_time_hold_traces].mean(axis=0)
    assert filters.first_lobe_sample(mean, polarity=-1) == 0
    assert mean[0] < -0.3 * np.abs(mean[:60]).max()
    t = np.arange(201, dtype=np.float64)
    gain = np.power(np.minimum(t, cfg.sec_threshold_sample), cfg.sec_b) * np.exp(
        cfg.sec_a * np.minimum(t, cfg.sec_threshold_sample))
    np.testing.assert_allclose(out, flat * gain, rtol=1e-5, atol=1e-6 * np.abs(out).max())
