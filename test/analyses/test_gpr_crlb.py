"""analyses/gpr_crlb.py on a 20 s generated sequence: the Cramer-Rao bound per window and the wheel's scale bias."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest


@pytest.fixture(scope="module")
def crlb(load_analysis):
    return load_analysis("gpr_crlb")


@pytest.fixture(scope="module")
def sim():
    from gpr_sim import SimConfig, simulate

    return simulate(SimConfig(site="nsh_b", seed=5, duration_s=20.0))


def test_the_bound_covers_only_moving_windows_and_grows_in_proportion_to_the_noise(crlb, sim):
    sig, dist_m, ratio = crlb.window_bounds(sim, 64)
    assert sig.size == dist_m.size == ratio.size >= 3  # 400 traces: up to 6 disjoint windows of 64
    assert (dist_m >= crlb.MOVING_M).all()
    assert np.isfinite(sig).all() and (sig > 0).all()
    assert ratio == pytest.approx(1.0, abs=0.05)  # the site's mean wave speed over the local one
    model = sim.subsurface.model
    try:
        sim.subsurface.model = dataclasses.replace(model, noise_counts=2.0 * model.noise_counts)
        doubled, _, _ = crlb.window_bounds(sim, 64)
    finally:
        sim.subsurface.model = model
    # the Fisher information scales with 1 / noise^2, so the bound with the noise
    np.testing.assert_allclose(doubled, 2.0 * sig, rtol=1e-9)


def test_the_wheels_scale_bias_is_the_generators_radius_error_up_to_its_slips(crlb, sim):
    radius_error = float(sim.truth.wheel_scale_error)
    expected_pct = 100.0 * (1.0 / (1.0 + radius_error) - 1.0)  # the wheel reads rolled / (1 + e)
    assert crlb.wheel_bias_pct(sim.sequence) == pytest.approx(expected_pct, abs=0.5)


def test_its_help_names_the_window(run_analysis):
    result = run_analysis("gpr_crlb", "--help")
    assert result.returncode == 0, result.stderr
    assert "--window WINDOW" in result.stdout and "Cramer-Rao" in result.stdout
