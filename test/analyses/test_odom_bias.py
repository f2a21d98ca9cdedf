"""analyses/odom_bias.py: scale bias, the noise share of it, the along-track roughness, config overrides."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bias(load_analysis):
    return load_analysis("odom_bias")


def test_the_scale_bias_is_the_sum_of_the_estimates_over_the_sum_of_the_truths_less_one_in_percent(bias):
    true = np.array([0.1, 0.2, 0.3])
    assert bias._bias_pct(1.05 * true, true) == pytest.approx(5.0)
    assert bias._bias_pct(np.array([0.1, 0.3, 0.3]), true) == pytest.approx(100.0 / 6.0)
    assert np.isnan(bias._bias_pct(np.array([]), np.array([])))


def test_estimates_proportional_to_the_truth_leave_no_noise_share_and_scatter_leaves_some(bias):
    rng = np.random.default_rng(0)
    true = rng.uniform(0.1, 0.3, 320)
    assert bias._noise_bias_pct(1.03 * true, true) == pytest.approx(0.0, abs=1e-9)
    assert bias._noise_bias_pct(true + rng.normal(0.0, 0.05, true.size), true) > 0.1
    assert np.isnan(bias._noise_bias_pct(true[:20], true[:20]))  # fewer than two blocks of 16


def test_white_noise_is_rough_and_a_flat_or_smooth_window_is_not(bias):
    rng = np.random.default_rng(1)
    noise = rng.normal(size=(4, 201, 64))
    assert bias.roughness(noise) == pytest.approx(np.full(4, 2.0), rel=0.05)  # E (x_i - x_j)^2 = 2 var
    flat = np.repeat(rng.normal(size=(2, 201, 1)), 64, axis=2)  # the same trace all along the window
    assert bias.roughness(flat) == pytest.approx([0.0, 0.0], abs=1e-6)
    smooth = np.sin(np.linspace(0, np.pi, 64))[None, None, :] * rng.normal(size=(2, 201, 1))
    assert (bias.roughness(smooth) < 0.05).all()


def test_field_overrides_are_read_as_yaml_and_unknown_fields_are_refused(bias):
    from gpr_common.errors import ConfigError
    from gpr_training.odom.config import TrainConfig

    got = bias._with_overrides(TrainConfig(), ["epochs=3", "calibrate_scale=false"], "--set")
    assert got.epochs == 3 and got.calibrate_scale is False
    with pytest.raises(ConfigError, match="--set"):
        bias._with_overrides(TrainConfig(), ["no_such_field=1"], "--set")


def test_its_help_names_the_weights_and_the_training_study(run_analysis):
    result = run_analysis("odom_bias", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: python analyses/odom_bias.py" in result.stdout
    for option in ("--weights FILE [FILE ...]", "--train-extra N", "--recipe {current,shipped}", "--data-dir"):
        assert option in result.stdout
