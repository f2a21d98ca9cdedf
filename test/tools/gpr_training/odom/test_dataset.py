"""Pair labels from the total station (sign from the wheel), and the pairs of a sequence."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_training.errors import DatasetError
from gpr_training.odom.config import LabelConfig
from gpr_training.odom.dataset import (
    find_sequence_folders,
    label_intervals,
    load_pairs,
    normalise_window,
    pairs_from_sequence,
    smooth_track,
    track_distance_m,
    ts_covers,
    wheel_displacement_m,
)

T0 = 1_700_000_000 * 10**9
S = 10**9


def test_the_smoother_reproduces_a_track_at_constant_velocity_between_and_at_its_samples():
    t = T0 + np.arange(0, 20 * S, S // 5)
    pos = np.stack([0.4 * (t - T0) * 1e-9, -0.1 * (t - T0) * 1e-9 + 2.0], axis=1)
    q = T0 + np.array([3 * S + 123_456_789, 7 * S, 11 * S + 10**8])
    got = smooth_track(t, pos, q, sigma_s=0.2)
    want = np.stack([0.4 * (q - T0) * 1e-9, -0.1 * (q - T0) * 1e-9 + 2.0], axis=1)
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_the_track_distance_is_the_arc_length_of_a_circle_not_its_chord():
    radius, omega = 2.0, 0.25  # rad/s: 0.5 m/s along the circle
    t = T0 + np.arange(0, 30 * S, S // 5)
    ang = omega * (t - T0) * 1e-9
    pos = np.stack([radius * np.cos(ang), radius * np.sin(ang), np.zeros_like(ang)], axis=1)
    t0, t1 = np.array([T0 + 5 * S]), np.array([T0 + 9 * S])
    arc = track_distance_m(t, pos, t0, t1, LabelConfig())
    np.testing.assert_allclose(arc, [0.5 * 4.0], rtol=2e-3)
    chord = 2 * radius * np.sin(omega * 4.0 / 2)
    assert abs(arc[0] - chord) > 0.03


def test_labels_of_a_forward_then_backward_run_are_signed_by_the_wheel_and_ignore_its_scale(make_run):
    seq, x_of_t = make_run(duration_s=20.0, speed_mps=0.5, reverse_at_s=10.0, wheel_scale=1.04,
                           ts_sigma_m=0.002)
    t0 = T0 + np.arange(1, 17) * S
    t1 = t0 + 400_000_000
    labels = label_intervals(seq, t0, t1, LabelConfig())
    true = x_of_t(t1) - x_of_t(t0)
    away_from_turn = np.abs((t0 - T0) * 1e-9 - 9.8) > 0.7
    assert labels.valid.all()
    np.testing.assert_allclose(labels.dist_m[away_from_turn], true[away_from_turn], atol=0.004)
    assert (np.sign(labels.dist_m[away_from_turn]) == np.sign(true[away_from_turn])).all()
    np.testing.assert_allclose(labels.wheel_m, 1.04 * true, atol=1e-9)


def test_pairs_near_a_total_station_gap_or_outside_its_span_are_unlabelled(make_run):
    seq, _ = make_run(duration_s=20.0, ts_gap_s=(8.0, 10.0))
    t0 = T0 + np.array([2 * S, 7 * S + 5 * 10**8, 9 * S, 12 * S, 19 * S + 9 * 10**8, -S])
    labels = label_intervals(seq, t0, t0 + 400_000_000, LabelConfig())
    np.testing.assert_array_equal(labels.valid, [True, False, False, True, False, False])
    assert np.isnan(labels.dist_m[~labels.valid]).all() and np.isfinite(labels.dist_m[labels.valid]).all()


def test_coverage_needs_two_sigma_of_margin_on_both_sides():
    t = T0 + np.arange(0, 10 * S, S // 5)
    cfg = LabelConfig(smooth_s=0.5)
    got = ts_covers(t, np.array([T0 + S // 2, T0 + S + 1]), np.array([T0 + 2 * S, T0 + 2 * S]), cfg)
    np.testing.assert_array_equal(got, [False, True])


def test_the_wheel_displacement_interpolates_and_is_nan_outside_the_log():
    t = T0 + np.arange(5) * S
    d = np.array([0.0, 1.0, 1.5, 1.0, 0.0])
    t0 = np.array([T0 + S // 2, T0 + 2 * S, T0 - 1])
    got = wheel_displacement_m(t, d, t0, np.array([T0 + 2 * S, T0 + 4 * S, T0 + S]))
    np.testing.assert_allclose(got[:2], [1.0, -1.5])
    assert np.isnan(got[2])


def test_a_sequence_gives_make_pairs_windows_normalised_and_shared_between_neighbours(make_run):
    from gpr_preproc.bscan import make_pairs
    from gpr_preproc.config import PreprocConfig

    seq, x_of_t = make_run(duration_s=12.0)
    sp = pairs_from_sequence(seq)
    expected = make_pairs(seq.gpr.t_ns, seq.gpr.counts, PreprocConfig.for_site("nsh_h"))
    assert len(sp) == len(expected) > 10
    assert sp.windows.dtype == np.float16 and sp.windows.shape[0] == len(sp) + 1
    np.testing.assert_array_equal(sp.curr_idx[:-1], sp.prev_idx[1:])
    for i in (0, len(sp) // 2, len(sp) - 1):
        prev, curr = sp.pair(i)
        np.testing.assert_allclose(prev, normalise_window(expected[i].prev), atol=2e-2)
        np.testing.assert_allclose(curr, normalise_window(expected[i].curr), atol=2e-2)
    assert sp.t_prev_ns.tolist() == [p.t_prev_ns for p in expected]
    ok = sp.labels.valid
    assert ok.mean() > 0.8
    true = x_of_t(sp.t_curr_ns[ok]) - x_of_t(sp.t_prev_ns[ok])
    np.testing.assert_allclose(sp.labels.dist_m[ok], true, atol=2e-3)


def test_pairs_loaded_by_worker_processes_are_those_of_one_process_in_folder_order(make_run, tmp_path):
    from bag_convert.csv_io import write_sequence

    folders = []
    for seed, site in ((1, "nsh_h"), (2, "gates_g"), (3, "nsh_b")):
        seq, _ = make_run(duration_s=8.0, seed=seed, site=site)
        folders.append(write_sequence(seq, tmp_path / str(seed)))
    one = load_pairs(folders)
    two = load_pairs(folders, workers=2)
    assert [sp.site for sp in two] == ["nsh_h", "gates_g", "nsh_b"]
    for a, b in zip(one, two, strict=True):
        assert a.name == b.name and len(a) == len(b) > 0
        np.testing.assert_array_equal(a.windows, b.windows)
        np.testing.assert_array_equal(a.labels.dist_m, b.labels.dist_m)


def test_normalised_windows_have_unit_rms_and_a_zero_window_stays_zero():
    x = np.random.default_rng(0).normal(0, 300.0, (3, 20, 8))
    x[1] = 0.0
    y = normalise_window(x)
    np.testing.assert_allclose(np.sqrt(np.mean(y[[0, 2]] ** 2, axis=(1, 2))), [1.0, 1.0], rtol=1e-5)
    assert not y[1].any()


def test_sequence_folders_are_found_directly_or_inside_a_parent(tmp_path):
    a = tmp_path / "1-2-nsh_b-cmu-gpr"
    b = tmp_path / "3-4-gates_g-cmu-gpr"
    a.mkdir()
    b.mkdir()
    assert find_sequence_folders([tmp_path]) == [a, b]
    assert find_sequence_folders([b]) == [b]
    with pytest.raises(DatasetError, match="holds none"):
        find_sequence_folders([tmp_path / "nothing"])


def test_the_trace_stream_cut_at_factor_one_gives_the_stored_pairs_their_stamps_and_labels(make_run):
    seq, _ = make_run(duration_s=12.0)
    sp = pairs_from_sequence(seq)
    st = sp.stream
    assert st.traces.dtype == np.float16 and st.traces.shape == (len(seq.gpr), 201)
    idx = np.array([0, 5, len(sp) - 1])
    prev, curr, t_prev, t_curr = st.cut(np.zeros(3, int), 8.0 * idx, np.ones(3), window_traces=64, step_traces=8)
    for j, i in enumerate(idx):
        want_prev, want_curr = sp.pair(i)
        np.testing.assert_allclose(normalise_window(prev[j]), want_prev, atol=2e-2)
        np.testing.assert_allclose(normalise_window(curr[j]), want_curr, atol=2e-2)
    assert t_prev.tolist() == sp.t_prev_ns[idx].tolist() and t_curr.tolist() == sp.t_curr_ns[idx].tolist()
    dist, valid = st.distance_m(t_prev, t_curr)
    ok = sp.labels.valid[idx]
    assert (valid == ok).all()
    np.testing.assert_allclose(dist[ok], np.abs(sp.labels.dist_m[idx][ok]), atol=1e-3)


def test_a_stream_resampled_by_a_factor_shows_that_many_times_the_distance_and_every_factorth_trace(make_run):
    from gpr_preproc import filters

    seq, _ = make_run(duration_s=12.0, speed_mps=0.5)
    st = pairs_from_sequence(seq).stream
    prev, curr, t_prev, t_curr = st.cut(np.zeros(2, int), np.array([20.0, 20.0]), np.array([1.0, 2.0]),
                                        window_traces=64, step_traces=8)
    dist, valid = st.distance_m(t_prev, t_curr)
    assert valid.all()
    # 20 traces/s at 0.5 m/s: k = 8 traces are 0.2 m, and 0.4 m when every second trace is kept
    np.testing.assert_allclose(dist, [0.2, 0.4], atol=2e-3)
    assert (t_curr - t_prev).tolist() == [400_000_000, 800_000_000]
    r = st.radius
    raw = st.traces.astype(np.float64)[20 - 2 * r : 20 + 2 * (72 + r) : 2]  # old traces 20 + 2 j, with margins
    want = filters.along_track(raw, st.gauss.astype(np.float64))[r:-r].T
    np.testing.assert_allclose(prev[1], want[:, :64], atol=1e-4)
    np.testing.assert_allclose(curr[1], want[:, 8:], atol=1e-4)


def test_pairs_recut_at_factor_one_are_the_pairs_and_at_a_factor_cover_that_many_times_the_distance(make_run):
    seq, _ = make_run(duration_s=12.0, speed_mps=0.5)
    sp = pairs_from_sequence(seq)
    prev, curr, dist, ok = sp.recut(1.0, window_traces=64, step_traces=8)
    np.testing.assert_allclose(prev, sp.windows[sp.prev_idx].astype(np.float32), atol=0.01)
    np.testing.assert_allclose(curr, sp.windows[sp.curr_idx].astype(np.float32), atol=0.01)
    np.testing.assert_allclose(dist[ok], np.abs(sp.labels.dist_m[ok]), atol=1e-3)
    _, _, fast, inside = sp.recut(1.5, window_traces=64, step_traces=8, rng=np.random.default_rng(0))
    assert 0 < inside.sum() < ok.sum()  # the widened span leaves the stream at its ends
    np.testing.assert_allclose(fast[inside], 1.5 * np.abs(sp.labels.dist_m[inside]), atol=3e-3)
    idx = np.flatnonzero(inside)[::3]
    sub_prev, _, sub_dist, _ = sp.recut(1.5, window_traces=64, step_traces=8, index=idx)
    np.testing.assert_allclose(sub_dist, fast[idx])
    assert sub_prev.shape == (idx.size, *prev.shape[1:])
