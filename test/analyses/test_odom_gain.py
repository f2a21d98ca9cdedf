"""analyses/odom_gain.py: the gain of the estimate over the truth between two speed factors, the native slope."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def gain(load_analysis):
    return load_analysis("odom_gain")


def test_an_estimate_linear_in_the_truth_has_its_slope_as_the_gain_of_every_pair(gain):
    true = np.array([[0.07, 0.14, 0.21], [0.10, 0.20, 0.30], [0.14, 0.28, 0.42]])  # factors 0.7, 1, 1.4
    est = 0.05 + 0.6 * true  # a reader that shrinks towards its prior
    ok = np.array([True, False, True])
    assert gain.pair_gains(true, est, ok) == pytest.approx([0.6, 0.6])
    assert gain.pair_gains(true, true, np.ones(3, bool)) == pytest.approx([1.0, 1.0, 1.0])  # reads the speed
    assert gain.pair_gains(true, np.full_like(true, 0.2), np.ones(3, bool)) == pytest.approx([0.0] * 3)  # its prior


def test_the_native_slope_is_the_least_squares_slope_of_the_estimate_on_the_truth(gain):
    true = np.linspace(0.1, 0.4, 20)
    assert gain.native_slope(true, 0.02 + 0.8 * true) == pytest.approx(0.8)


def test_its_help_names_the_two_speed_factors(run_analysis):
    result = run_analysis("odom_gain", "--help")
    assert result.returncode == 0, result.stderr
    assert "--factors LOW HIGH" in result.stdout and "--data-dir" in result.stdout
