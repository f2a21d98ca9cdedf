"""Odometry metrics against hand-computed answers."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_training.errors import TrainingInputError
from gpr_training.odom.metrics import displacement_metrics, odometry_report


def test_scale_errors_per_sequence_give_their_biases_and_nothing_after_removing_them():
    true = np.array([0.2, 0.3, -0.1, 0.25, 0.25])
    seq = np.array(["a", "a", "a", "b", "b"])
    est = np.where(seq == "a", 1.1, 0.9) * true
    m = displacement_metrics(est, true, seq)
    assert m.bias_by_sequence == pytest.approx({"a": 0.1, "b": -0.1})
    assert m.mean_abs_bias == pytest.approx(0.1)
    assert m.rmse_debiased_m == pytest.approx(0.0, abs=1e-12)
    assert m.rmse_m == pytest.approx(np.sqrt(np.mean((0.1 * true) ** 2)))
    assert (m.n_pairs, m.n_sequences) == (5, 2)


def test_backward_passes_add_to_the_distance_instead_of_cancelling():
    true = np.array([0.2, -0.2])
    m = displacement_metrics(np.array([0.22, -0.22]), true, ["s", "s"])
    assert m.bias_by_sequence["s"] == pytest.approx(0.1)
    wrong_sign = displacement_metrics(np.array([0.2, 0.2]), true, ["s", "s"])
    assert wrong_sign.bias_by_sequence["s"] == pytest.approx(-1.0)


def test_noise_without_bias_is_all_debiased_rmse():
    true = np.array([0.2, 0.2, 0.2, 0.2])
    est = true + np.array([0.01, -0.01, 0.01, -0.01])
    m = displacement_metrics(est, true, ["x"] * 4)
    assert m.mean_abs_bias == pytest.approx(0.0, abs=1e-12)
    assert m.rmse_m == pytest.approx(0.01) and m.rmse_debiased_m == pytest.approx(0.01)


def test_the_mask_selects_pairs_and_non_finite_values_inside_it_are_errors():
    true = np.array([0.2, np.nan, 0.2])
    est = np.array([0.3, 0.1, 0.2])
    m = displacement_metrics(est, true, ["a", "a", "b"], mask=np.isfinite(true))
    assert m.n_pairs == 2 and m.rmse_m == pytest.approx(np.sqrt(0.01 / 2))
    with pytest.raises(TrainingInputError, match="non-finite"):
        displacement_metrics(est, true, ["a", "a", "b"])
    with pytest.raises(TrainingInputError, match=r"est_m: expected shape \(3,\)"):
        displacement_metrics(est[:2], true, ["a", "a", "b"])


def test_no_selected_pair_gives_nan_figures():
    m = displacement_metrics(np.zeros(2), np.ones(2), ["a", "a"], mask=np.zeros(2, bool))
    assert m.n_pairs == 0 and np.isnan(m.rmse_m) and np.isnan(m.mean_abs_bias)


def test_the_report_compares_gpr_and_wheel_on_all_and_on_salient_pairs():
    true = np.array([0.2, 0.2, 0.2, 0.2])
    gpr = np.array([0.2, 0.2, 0.4, 0.0])
    wheel = 1.03 * true
    salient = np.array([True, True, False, False])
    report = odometry_report(true, gpr, wheel, ["s"] * 4, salient=salient)
    assert set(report) == {"all", "salient"}
    assert report["salient"]["gpr"].rmse_m == 0.0 and report["salient"]["gpr"].n_pairs == 2
    assert report["all"]["gpr"].rmse_m == pytest.approx(np.sqrt(0.02))
    assert report["salient"]["wheel"].mean_abs_bias == pytest.approx(0.03)
    row = report["all"]["wheel"].as_row()
    assert row["mean_abs_bias_pct"] == pytest.approx(3.0) and row["rmse_cm"] == pytest.approx(0.6)
    assert set(odometry_report(true, gpr, wheel, ["s"] * 4)) == {"all"}
