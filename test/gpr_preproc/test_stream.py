"""The streaming preprocessor gives the batch pairs, with a stated look-ahead and bounded memory."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_preproc.bscan import BScanPair, make_pairs
from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import MalformedTraceError, PreprocError
from gpr_preproc.stream import StreamingPreprocessor


def _stream(cfg: PreprocConfig, t_ns: np.ndarray, counts: np.ndarray) -> list[BScanPair]:
    proc = StreamingPreprocessor(cfg)
    out: list[BScanPair] = []
    for t, c in zip(t_ns, counts, strict=True):
        out.extend(proc.push(int(t), c))
    out.extend(proc.flush())
    return out


def _assert_same_pairs(stream: list[BScanPair], batch: list[BScanPair]) -> None:
    assert len(stream) == len(batch)
    scale = max(float(np.abs(p.curr).max()) for p in batch)
    for s, b in zip(stream, batch, strict=True):
        for field in ("pair_index", "segment", "t_prev_ns", "t_curr_ns"):
            assert getattr(s, field) == getattr(b, field)
        assert s.trace_interval_s == b.trace_interval_s
        assert s.prev.shape == b.prev.shape
        np.testing.assert_allclose(s.prev, b.prev, rtol=0, atol=1e-5 * scale)
        np.testing.assert_allclose(s.curr, b.curr, rtol=0, atol=1e-5 * scale)


CONFIGS = {
    "defaults": PreprocConfig(window_traces=16, pair_step_traces=4),
    "background_and_resampling": PreprocConfig(
        window_traces=16, pair_step_traces=4, background_enabled=True, background_traces=21, resample_rows=96
    ),
    "wide_gaussian_step_longer_than_window": PreprocConfig(
        window_traces=6, pair_step_traces=9, gauss_sigma_traces=2.5, background_enabled=True,
        background_traces=5,
    ),
    "no_along_track_filters": PreprocConfig(window_traces=16, pair_step_traces=16, gauss_enabled=False),
    "nsh_h_preset": PreprocConfig.for_site("nsh_h", window_traces=10, pair_step_traces=3),
    "segment_zero_time": PreprocConfig(
        window_traces=16, pair_step_traces=4, zero_time_mode="segment", zero_time_traces=12,
        zero_time_pick="first_negative", zero_time_sample=0,
    ),
    "window_wavelet_dataset_zero_time": PreprocConfig(
        window_traces=16, pair_step_traces=4, wavelet_mode="window", zero_time_pick="first_negative",
        zero_time_sample=0,
    ),
    "segment_zero_time_with_background": PreprocConfig(
        window_traces=16, pair_step_traces=4, zero_time_mode="segment", zero_time_traces=16,
        background_enabled=True, background_traces=5,
    ),
}


@pytest.mark.parametrize("cfg", CONFIGS.values(), ids=CONFIGS.keys())
def test_streaming_equals_batch_on_a_synthetic_bscan_with_hyperbolas_noise_and_gaps(make_sequence, cfg):
    t, counts = make_sequence(260, seed=7, gaps=(100, 190))
    batch = make_pairs(t, counts, cfg)
    assert {p.segment for p in batch} == {0, 1, 2}
    _assert_same_pairs(_stream(cfg, t, counts), batch)


@pytest.mark.parametrize("mode", ["trace", "segment"])
def test_segments_shorter_than_the_filter_radius_still_match_batch(make_sequence, mode):
    cfg = PreprocConfig(window_traces=2, pair_step_traces=1, background_enabled=True, background_traces=31,
                        zero_time_mode=mode, zero_time_traces=2)
    t, counts = make_sequence(40, seed=2, gaps=(3, 6, 20))  # segments of 3, 3, 14, 20 traces
    batch = make_pairs(t, counts, cfg)
    assert [sum(p.segment == s for p in batch) for s in range(4)] == [1, 1, 12, 18]
    _assert_same_pairs(_stream(cfg, t, counts), batch)


def test_flush_emits_the_pairs_of_the_last_segment_as_batch_does(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    t, counts = make_sequence(40)
    proc = StreamingPreprocessor(cfg)
    before = [p for t_i, c in zip(t, counts, strict=True) for p in proc.push(int(t_i), c)]
    at_end = proc.flush()
    # the last window (traces 32..39) waits for the look-ahead of 3 traces that never comes
    assert len(before) == 7 and len(at_end) == 1
    _assert_same_pairs(before + at_end, make_pairs(t, counts, cfg))
    assert proc.flush() == []


def test_the_next_trace_after_a_flush_starts_a_new_segment_with_indices_continuing(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    t, counts = make_sequence(40)
    proc = StreamingPreprocessor(cfg)
    first = [p for t_i, c in zip(t, counts, strict=True) for p in proc.push(int(t_i), c)] + proc.flush()
    later = t + (t[-1] - t[0]) + 50_000_000  # the stream resumes right after, no gap in the stamps
    second = [p for t_i, c in zip(later, counts, strict=True) for p in proc.push(int(t_i), c)] + proc.flush()
    assert [p.pair_index for p in second] == list(range(len(first), 2 * len(first)))
    assert {p.segment for p in second} == {1}
    np.testing.assert_array_equal(second[0].curr, first[0].curr)


def test_a_flush_keeps_the_last_stamp_so_an_older_trace_is_still_rejected(make_sequence):
    t, counts = make_sequence(20)
    proc = StreamingPreprocessor(PreprocConfig(window_traces=8, pair_step_traces=4))
    for t_i, c in zip(t, counts, strict=True):
        proc.push(int(t_i), c)
    proc.flush()
    with pytest.raises(MalformedTraceError) as info:
        proc.push(int(t[5]), counts[5])
    assert info.value.reason == "stamp_backwards"


def test_lookahead_is_the_sum_of_the_along_track_radii_and_stated_in_seconds():
    default = StreamingPreprocessor(PreprocConfig())
    assert default.lookahead_traces == 3  # Gaussian sigma 1, truncate 3
    assert default.lookahead_s() == pytest.approx(0.15)  # at 20 traces/s
    assert default.lookahead_s(trace_rate_hz=10.0) == pytest.approx(0.3)
    with_bg = StreamingPreprocessor(PreprocConfig(background_enabled=True))
    assert with_bg.lookahead_traces == 25 + 3
    assert with_bg.lookahead_s() == pytest.approx(1.4)
    assert StreamingPreprocessor(PreprocConfig(gauss_enabled=False)).lookahead_traces == 0


@pytest.mark.parametrize("cfg", CONFIGS.values(), ids=CONFIGS.keys())
def test_a_pair_comes_out_with_the_push_of_its_last_trace_plus_the_lookahead(make_sequence, cfg):
    t, counts = make_sequence(60)
    proc = StreamingPreprocessor(cfg)
    emitted_at = {}
    for i, (t_i, c) in enumerate(zip(t, counts, strict=True)):
        for p in proc.push(int(t_i), c):
            emitted_at[p.pair_index] = i
    W, k, la = cfg.window_traces, cfg.pair_step_traces, proc.lookahead_traces
    expected = {m - 1: m * k + W - 1 + la for m in range(1, 60) if m * k + W - 1 + la < 60}
    assert emitted_at == expected


def test_window_stamps_and_pair_indices_are_known_across_a_gap():
    cfg = PreprocConfig(window_traces=5, pair_step_traces=5)
    dt = 50_000_000
    t = np.concatenate([10**18 + dt * np.arange(15), 10**18 + 10**9 + dt * np.arange(20)]).astype(np.int64)
    counts = np.random.default_rng(0).integers(-2000, 2000, (35, 201)).astype(np.int16)
    pairs = _stream(cfg, t, counts)
    assert [(p.pair_index, p.segment) for p in pairs] == [(0, 0), (1, 0), (2, 1), (3, 1), (4, 1)]
    # odd W = 5: the window stamp is the stamp of its third trace
    assert [p.t_curr_ns for p in pairs] == [t[7], t[12], t[15 + 7], t[15 + 12], t[15 + 17]]
    assert [p.t_prev_ns for p in pairs] == [t[2], t[7], t[15 + 2], t[15 + 7], t[15 + 12]]


BAD_TRACES = {
    "wrong_length": lambda t, c: (t, c[:200]),
    "wrong_shape": lambda t, c: (t, c[None, :]),
    "non_finite": lambda t, c: (t, np.where(np.arange(201) == 3, np.inf, c.astype(np.float32))),
    "wrong_type": lambda t, c: (float(t), c),
    "stamp_backwards": lambda t, c: (t - 200_000_000, c),
    "stamp_repeated": lambda t, c: (t, c),
    "text_samples": lambda t, c: (t, np.array(["a"] * 201)),
}


@pytest.mark.parametrize("bad", BAD_TRACES.values(), ids=BAD_TRACES.keys())
def test_a_bad_trace_is_rejected_without_changing_state(make_sequence, bad):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    _, counts = make_sequence(50)
    t = 10**18 + 50_000_000 * np.arange(50, dtype=np.int64)
    clean = _stream(cfg, t, counts)
    proc = StreamingPreprocessor(cfg)
    out = []
    for i, (t_i, c) in enumerate(zip(t, counts, strict=True)):
        out.extend(proc.push(int(t_i), c))
        if i in (5, 21, 30):
            with pytest.raises(MalformedTraceError) as info:
                proc.push(*bad(int(t_i), c))
            assert isinstance(info.value, PreprocError)
            assert info.value.reason in MalformedTraceError.REASONS
    out.extend(proc.flush())
    _assert_same_pairs(out, clean)


def test_malformed_trace_messages_name_the_problem():
    proc = StreamingPreprocessor(PreprocConfig())
    proc.push(1_000, np.zeros(201, dtype=np.int16))
    with pytest.raises(MalformedTraceError, match="200 samples, expected 201") as info:
        proc.push(2_000, np.zeros(200, dtype=np.int16))
    assert info.value.reason == "wrong_length"
    with pytest.raises(MalformedTraceError, match="non-finite sample.*first at sample 9") as info:
        proc.push(2_000, np.where(np.arange(201) == 9, np.nan, 0.0))
    assert info.value.reason == "non_finite"
    with pytest.raises(MalformedTraceError, match="stamp 500 ns is not after .* 1000 ns") as info:
        proc.push(500, np.zeros(201, dtype=np.int16))
    assert info.value.reason == "stamp_backwards"
    assert proc.last_stamp_ns == 1_000


def test_drop_bad_in_batch_drops_the_traces_streaming_rejects(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    t, counts = make_sequence(60)
    t = t.copy()
    c = counts.astype(np.float64)
    t[10] = t[8]  # backwards
    c[20, 4] = np.nan
    t[31] = t[30]  # repeated
    proc = StreamingPreprocessor(cfg)
    out, rejected = [], 0
    for t_i, c_i in zip(t, c, strict=True):
        try:
            out.extend(proc.push(int(t_i), c_i))
        except MalformedTraceError:
            rejected += 1
    out.extend(proc.flush())
    assert rejected == 3
    _assert_same_pairs(out, make_pairs(t, c, cfg, drop_bad=True))


def test_reset_forgets_everything_and_optionally_keeps_counting(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4)
    t, counts = make_sequence(30)
    proc = StreamingPreprocessor(cfg)
    first = [p for t_i, c in zip(t, counts, strict=True) for p in proc.push(int(t_i), c)]
    proc.reset()
    assert proc.last_stamp_ns is None and proc.segment == 0 and proc.next_pair_index == 0
    again = [p for t_i, c in zip(t, counts, strict=True) for p in proc.push(int(t_i), c)]
    _assert_same_pairs(again, first)
    proc.reset(keep_indices=True)
    kept = [p for t_i, c in zip(t, counts, strict=True) for p in proc.push(int(t_i), c)]
    assert kept[0].pair_index == len(first) and kept[0].segment == 1


def test_gaps_are_counted_and_memory_stays_bounded(make_sequence):
    cfg = PreprocConfig(window_traces=8, pair_step_traces=4, background_enabled=True, background_traces=11)
    t, counts = make_sequence(400, gaps=(100, 250))
    proc = StreamingPreprocessor(cfg)
    in_flight = []
    for t_i, c in zip(t, counts, strict=True):
        proc.push(int(t_i), c)
        in_flight.append(len(proc._stamps))
    assert proc.gap_count == 2 and proc.segment == 2
    assert max(in_flight) == proc.lookahead_traces  # traces pushed but not yet final


@pytest.mark.parametrize("site", ["gates_g", "nsh_b", "nsh_h"])
def test_streaming_equals_batch_on_a_generated_sequence(tmp_path, site):
    from bag_convert.csv_io import read_sequence
    from gpr_sim import SimConfig, simulate_to

    seq = read_sequence(simulate_to(tmp_path, SimConfig(site=site, seed=901, duration_s=30.0)))
    cfg = PreprocConfig.for_site(site)
    assert cfg.zero_time_mode == "segment"  # the shipped default; trace mode is covered above
    batch = make_pairs(seq.gpr.t_ns, seq.gpr.counts, cfg)
    proc = StreamingPreprocessor(cfg)
    stream = [p for t, c in zip(seq.gpr.t_ns.tolist(), seq.gpr.counts, strict=True) for p in proc.push(t, c)]
    stream += proc.flush()
    assert len(batch) > 50 and len(stream) == len(batch)
    for s, b in zip(stream, batch, strict=True):
        assert (s.pair_index, s.t_prev_ns, s.t_curr_ns) == (b.pair_index, b.t_prev_ns, b.t_curr_ns)
        assert s.segment == b.segment
        scale = max(float(np.abs(b.curr).max()), 1e-12)
        np.testing.assert_allclose(s.prev, b.prev, atol=1e-5 * scale)
        np.testing.assert_allclose(s.curr, b.curr, atol=1e-5 * scale)
