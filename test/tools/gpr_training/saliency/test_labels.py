"""Labels: the odometry-error rule, the reflector-energy rule, pair trace spans, class balance, folds."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_preproc.bscan import make_pairs
from gpr_preproc.config import PreprocConfig
from gpr_training.errors import LabelError, TrainingInputError
from gpr_training.saliency.labels import (
    class_balance,
    fold_of_sequences,
    odom_error_labels,
    pair_trace_spans,
    reflector_energy_labels,
    reflector_snr,
)


def test_a_pair_is_salient_when_the_unsigned_odometry_error_is_below_the_threshold():
    est = np.array([0.20, 0.25, 0.10, 0.31, 0.0])
    true = np.array([0.21, -0.25, -0.20, 0.30, np.nan])
    salient, error = odom_error_labels(est, true, max_error_m=0.02)
    np.testing.assert_allclose(error[:4], [-0.01, 0.0, -0.10, 0.01], atol=1e-12)
    assert np.isnan(error[4])
    assert salient.tolist() == [True, True, False, True, False]


def test_pairs_outside_the_valid_mask_are_neither_salient_nor_given_an_error():
    salient, error = odom_error_labels(
        np.array([0.2, 0.2]), np.array([0.2, 0.2]), np.array([True, False]), max_error_m=0.05
    )
    assert salient.tolist() == [True, False]
    assert np.isnan(error[1])


def test_a_valid_pair_without_an_estimate_and_mismatched_arrays_are_errors():
    with pytest.raises(TrainingInputError, match="non-finite"):
        odom_error_labels(np.array([np.nan]), np.array([0.2]), np.array([True]), max_error_m=0.02)
    with pytest.raises(TrainingInputError, match=r"expected shape \(2,\)"):
        odom_error_labels(np.zeros(3), np.zeros(2), max_error_m=0.02)


def test_with_speed_factors_every_row_must_be_within_its_factor_times_the_tolerance():
    est = np.array([[0.20, 0.20, 0.20], [0.25, 0.20, 0.26], [0.15, 0.15, 0.17]])
    true = np.array([[0.20, 0.20, 0.20], [0.26, 0.26, 0.26], [0.16, 0.16, 0.16]])
    salient, error = odom_error_labels(est, true, max_error_m=0.02, factors=(1.0, 1.3, 0.8))
    # pair 1 reads its prior at 1.3x (6 cm off, beyond 2.6 cm); pair 2 is 1 cm off at 0.8x (within 1.6 cm)
    assert salient.tolist() == [True, False, True]
    np.testing.assert_allclose(error, 0.0, atol=1e-12)
    with pytest.raises(TrainingInputError, match="need 3 factors"):
        odom_error_labels(est, true, max_error_m=0.02)


@pytest.mark.parametrize("window_traces", [8, 9])
def test_the_trace_spans_of_pairs_are_the_traces_their_windows_were_cut_from(window_traces):
    rng = np.random.default_rng(4)
    t_ns = 1_700_000_000 * 10**9 + np.cumsum(rng.integers(45_000_000, 55_000_000, 80))
    counts = rng.normal(0.0, 100.0, (80, 201)).astype(np.int16)
    cfg = PreprocConfig(window_traces=window_traces, pair_step_traces=3)
    pairs = make_pairs(t_ns, counts, cfg)
    start, stop = pair_trace_spans(
        t_ns,
        np.array([p.t_prev_ns for p in pairs]),
        np.array([p.t_curr_ns for p in pairs]),
        window_traces=window_traces,
    )
    assert start.tolist() == [3 * i for i in range(len(pairs))]
    assert (stop - start).tolist() == [window_traces + 3] * len(pairs)


def test_the_reflector_snr_is_the_mean_echo_energy_over_the_pair_by_the_noise_energy_of_a_trace():
    t = np.arange(20) * 50_000_000
    energy = np.zeros(20)
    energy[10:] = 400.0
    # windows of 4 traces, pair step 2: a pair covering traces [0, 6) and one covering [8, 14)
    t_prev = np.array([t[1] + (t[2] - t[1]) // 2, t[9] + (t[10] - t[9]) // 2])
    t_curr = np.array([t[3] + (t[4] - t[3]) // 2, t[11] + (t[12] - t[11]) // 2])
    snr = reflector_snr(
        t, energy, t_prev, t_curr, noise_sigma_counts=2.0, samples_per_trace=10, window_traces=4
    )
    np.testing.assert_allclose(snr, [0.0, (4 * 400.0 / 6) / 40.0])
    assert reflector_energy_labels(snr, min_snr=1.0).tolist() == [False, True]
    assert reflector_energy_labels(np.array([np.nan, 2.0]), min_snr=1.0).tolist() == [False, True]


def test_the_class_balance_counts_salient_pairs_per_site_within_the_mask():
    salient = np.array([True, False, True, True, False])
    site = np.array(["nsh_b", "nsh_b", "gates_g", "gates_g", "gates_g"])
    out = class_balance(salient, site, mask=np.array([True, True, True, False, True]))
    assert list(out) == ["gates_g", "nsh_b", "overall"]
    assert (out["gates_g"].n_pairs, out["gates_g"].n_salient) == (2, 1)
    assert (out["nsh_b"].n_pairs, out["nsh_b"].n_salient) == (2, 1)
    assert out["overall"].salient_fraction == pytest.approx(0.5)


def test_cross_fitting_folds_alternate_by_name_within_each_site():
    names = ["3-b", "1-a", "2-a", "1-b", "4-a", "3-a", "2-b", "4-b"]
    sites = ["b", "a", "a", "b", "a", "a", "b", "b"]
    fold = fold_of_sequences(names, sites, folds=2)
    by_name = dict(zip(names, fold.tolist(), strict=True))
    assert [by_name[f"{i}-a"] for i in range(1, 5)] == [0, 1, 0, 1]
    assert [by_name[f"{i}-b"] for i in range(1, 5)] == [0, 1, 0, 1]


def test_a_site_with_fewer_sequences_than_folds_is_refused():
    with pytest.raises(LabelError, match="site b has 1 sequences"):
        fold_of_sequences(["1-a", "2-a", "1-b"], ["a", "a", "b"], folds=2)
