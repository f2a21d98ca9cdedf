"""OdomEstimator: arrays in, distance and variance out, the same one by one and in batches."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_odom.errors import OdomInputError, WeightsError
from gpr_odom.inference import OdomEstimator
from gpr_odom.velocity import ReadingStretch
from gpr_odom.weights import load_weights, save_weights


@pytest.fixture
def pairs():
    rng = np.random.default_rng(0)
    return rng.normal(0, 500.0, (5, 201, 64)), rng.normal(0, 500.0, (5, 201, 64))


def test_one_by_one_and_batched_estimates_agree_and_carry_the_sites_variance(tiny_weights, pairs):
    est = OdomEstimator.from_file(tiny_weights, site="nsh_b")
    prev, curr = pairs
    dist, var = est.estimate_batch(prev, curr, batch_size=2)
    assert dist.shape == var.shape == (5,) and (dist >= 0).all()
    for i in range(5):
        one = est.estimate(prev[i], curr[i])
        assert one.dist_m == pytest.approx(dist[i], rel=1e-5, abs=1e-7)
        assert one.variance_m2 == pytest.approx(1e-4 + (0.02 * one.dist_m) ** 2)
    assert est.model_id.startswith("odom:") and len(est.model_id) == 13


def test_a_site_without_its_own_variance_uses_the_unknown_sites(tiny_weights, pairs):
    est = OdomEstimator.from_file(tiny_weights, site="gates_g")
    one = est.estimate(pairs[0][0], pairs[1][0])
    assert one.variance_m2 == pytest.approx(4e-4 + (0.05 * one.dist_m) ** 2)


def test_a_sites_reading_stretch_in_the_manifest_is_applied_after_the_clip_and_a_bad_one_names_the_file(
    tiny_weights, pairs, tmp_path
):
    loaded = load_weights(tiny_weights)
    doc = {k: loaded.manifest[k] for k in ("variance_model", "git_commit")}
    stretched = save_weights(tmp_path / "s" / "odomnet.pt", loaded.model, {**doc, "reading_stretch": {
        "nsh_b": [0.8, 0.15]}}).with_suffix(".pt")
    plain = OdomEstimator.from_file(tiny_weights, site="nsh_b").estimate_batch(*pairs)[0]
    dist, var = OdomEstimator.from_file(stretched, site="nsh_b").estimate_batch(*pairs)
    np.testing.assert_allclose(dist, ReadingStretch(0.8, 0.15).apply(plain), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(var, 1e-4 + (0.02 * dist) ** 2)
    other = OdomEstimator.from_file(stretched, site="nsh_h").estimate_batch(*pairs)[0]  # no stretch of its own
    np.testing.assert_allclose(other, OdomEstimator.from_file(tiny_weights, site="nsh_h").estimate_batch(*pairs)[0])
    bad = save_weights(tmp_path / "b" / "odomnet.pt", loaded.model, {**doc, "reading_stretch": {
        "nsh_b": [-1.0, 0.15]}}).with_suffix(".pt")
    with pytest.raises(WeightsError, match=r"odomnet.pt: manifest's entry for 'nsh_b': reading stretch must be"):
        OdomEstimator.from_file(bad, site="nsh_b")


def test_wrong_shapes_and_non_finite_windows_are_refused(tiny_weights):
    est = OdomEstimator.from_file(tiny_weights)
    good = np.zeros((201, 64))
    with pytest.raises(OdomInputError, match=r"prev: expected shape \(201, 64\), got \(200, 64\)"):
        est.estimate(np.zeros((200, 64)), good)
    bad = good.copy()
    bad[3, 3] = np.nan
    with pytest.raises(OdomInputError, match="curr: holds non-finite"):
        est.estimate(good, bad)
    with pytest.raises(OdomInputError, match=r"expected shape \(N, 201, 64\)"):
        est.estimate_batch(good, good)


def test_an_unknown_site_is_a_weights_error_naming_the_file(tiny_weights):
    with pytest.raises(WeightsError, match=f"{tiny_weights}: site 'moon'"):
        OdomEstimator.from_file(tiny_weights, site="moon")


@pytest.fixture(scope="module")
def held_out_pairs():
    """A 40 s nsh_h sequence from a seed no benchmark split uses, preprocessed and cut into pairs."""
    from gpr_sim import SimConfig, simulate
    from gpr_training.odom.dataset import pairs_from_sequence

    return pairs_from_sequence(simulate(SimConfig(site="nsh_h", seed=4242, duration_s=40.0)).sequence)


def test_the_shipped_networks_estimate_rises_with_the_speed_of_a_held_out_window(held_out_pairs):
    est = OdomEstimator.from_file(site="nsh_h")
    sp = held_out_pairs
    moving = np.flatnonzero(sp.labels.valid & (np.abs(sp.labels.dist_m) > 0.1))
    index = moving[:: max(1, moving.size // 12)][:12]
    medians = []
    for factor in (0.6, 0.8, 1.0, 1.25, 1.5):  # the same ground seen this many times faster
        prev, curr, true, ok = sp.recut(factor, window_traces=64, step_traces=8, index=index,
                                        rng=np.random.default_rng(0))
        dist, _ = est.estimate_batch(prev[ok], curr[ok])
        medians.append(float(np.median(dist)))
    assert np.all(np.diff(medians) > 0), medians
