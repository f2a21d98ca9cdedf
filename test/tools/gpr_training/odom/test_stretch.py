"""Each site's reading stretch, fitted on the gate-kept moving held-out pairs."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_odom.velocity import fit_variance_model
from gpr_training.odom.stretch import fit_site_stretches, slope_interval


def test_each_site_is_stretched_to_slope_one_on_its_kept_moving_pairs_and_its_variance_refitted():
    rng = np.random.default_rng(0)
    n = 6000
    site = np.repeat([0, 1], n // 2)
    true = rng.uniform(0.0, 0.45, n)
    kept = rng.random(n) < 0.5
    slope = np.where(site == 0, 0.8, 0.95)
    est = 0.2 + slope * (true - 0.2) + rng.normal(0.0, 0.01, n)
    est[~kept] = 0.2 + 0.3 * (true[~kept] - 0.2)  # the pairs the gate drops read near the prior: not fitted on
    a, b = fit_site_stretches(est, true, site, ("gates_g", "nsh_b"), kept, min_pairs=100)
    assert (a.site, b.site) == ("gates_g", "nsh_b")
    assert a.stretch.slope == pytest.approx(0.8, abs=0.01) and b.stretch.slope == pytest.approx(0.95, abs=0.01)
    for r, s in ((a, 0), (b, 1)):
        fit = (site == s) & kept & (true >= 0.05)
        assert r.n_fit == int(fit.sum())
        out = r.stretch.apply(est[fit])
        assert np.polyfit(true[fit], out, 1)[0] == pytest.approx(1.0, abs=0.01)
        assert out.mean() == pytest.approx(est[fit].mean(), abs=1e-3)  # the scale kept (bar a few clipped at 0)
        sel = site == s
        assert r.variance == fit_variance_model(r.stretch.apply(np.maximum(est[sel], 0.0)), true[sel])


def test_a_site_with_too_few_kept_moving_pairs_or_a_flat_reading_is_left_as_it_is():
    true = np.linspace(0.0, 0.4, 400)
    site = np.repeat([0, 1], 200)
    kept = np.ones(400, dtype=bool)
    kept[:150] = False  # site 0: 50 kept pairs, all moving
    est = np.where(site == 0, true, 0.4 - true)  # site 1 reads lower the faster it goes
    few, flat = fit_site_stretches(est, true, site, ["gates_g", "nsh_b"], kept, min_pairs=100)
    assert few.stretch is None and "50 kept moving pairs, fewer than 100" in few.reason
    assert flat.stretch is None and "do not rise" in flat.reason
    for r, s in ((few, 0), (flat, 1)):  # the variance model training fits, on the estimates as they are
        assert r.variance == fit_variance_model(est[site == s], true[site == s])


def _sequences_with_slopes(slopes, rng, pairs=200):
    """Pairs of one sequence per slope: truth uniform 5-45 cm, read about 25 cm with that slope, 1 cm noise."""
    true = rng.uniform(0.05, 0.45, (len(slopes), pairs))
    est = 0.25 + np.asarray(slopes)[:, None] * (true - 0.25) + rng.normal(0.0, 0.01, true.shape)
    return est.ravel(), true.ravel(), np.repeat(np.arange(len(slopes)), pairs)


def test_the_slope_interval_is_the_spread_between_sequences_not_between_pairs():
    rng = np.random.default_rng(0)
    alike = _sequences_with_slopes([0.85] * 30, rng)
    lo, hi = slope_interval(*alike)
    assert lo < 0.85 < hi and hi - lo < 0.01  # 6000 pairs of one slope: known to a few thousandths

    slopes = 0.85 + 0.05 * rng.standard_normal(30)
    est, true, seq = _sequences_with_slopes(slopes, rng)
    lo, hi = slope_interval(est, true, seq)
    se = slopes.std(ddof=1) / np.sqrt(slopes.size)  # the slope of the pooled pairs is about the sequences' mean
    assert lo < slopes.mean() < hi and 2 * 1.645 * se * 0.7 < hi - lo < 2 * 1.645 * se * 1.3
    assert slope_interval(est, true, seq) == (lo, hi)  # seeded

    site = np.zeros(seq.size, dtype=int)
    (r,) = fit_site_stretches(est, true, site, ["nsh_h"], np.ones(seq.size, bool), sequence=seq)
    assert r.n_sequences == 30 and r.slope_interval == (lo, hi)
    (r,) = fit_site_stretches(est, true, site, ["nsh_h"], np.ones(seq.size, bool))
    assert r.n_sequences == 0 and r.slope_interval is None
