"""SaliencyGate: arrays in, score + decision + threshold + model id out."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gpr_saliency.errors import SaliencyInputError
from gpr_saliency.inference import SaliencyGate


@pytest.fixture
def gate(tmp_path, small_cfg, weights_writer) -> SaliencyGate:
    return SaliencyGate.from_file(weights_writer(tmp_path / "hvs.pt", small_cfg, threshold=0.5))


def test_the_score_is_the_sigmoid_of_the_networks_logit_and_the_decision_compares_it(gate, small_cfg):
    rng = np.random.default_rng(0)
    prev, curr = rng.normal(size=(2, small_cfg.rows, small_cfg.window_traces)).astype(np.float32)
    with torch.no_grad():
        logit = float(gate.model(torch.from_numpy(prev)[None], torch.from_numpy(curr)[None])[0])
    d = gate.decide(prev, curr)
    assert d.score == pytest.approx(1 / (1 + np.exp(-logit)), rel=1e-5)
    assert d.salient == (d.score >= 0.5) and d.threshold == 0.5
    assert d.model_id.startswith("hvs:") and len(d.model_id) == 12


def test_a_batch_gives_the_single_pair_scores(gate, small_cfg):
    rng = np.random.default_rng(1)
    prev = rng.normal(size=(5, small_cfg.rows, small_cfg.window_traces))
    curr = rng.normal(size=(5, small_cfg.rows, small_cfg.window_traces))
    scores, salient = gate.decide_batch(prev, curr, batch_size=2)
    one = [gate.decide(p, c).score for p, c in zip(prev, curr, strict=True)]
    np.testing.assert_allclose(scores, one, rtol=1e-5)
    assert salient.tolist() == [s >= 0.5 for s in scores]


def test_the_threshold_comes_from_the_manifest_unless_overridden(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "hv.pt", small_cfg.replace(variant="hv"), threshold=0.25)
    assert SaliencyGate.from_file(path, variant="hv").threshold == 0.25
    assert SaliencyGate.from_file(path, variant="hv", threshold=-1.0).threshold == 0.25
    assert SaliencyGate.from_file(path, variant="hv", threshold=0.8).threshold == 0.8
    always = SaliencyGate.from_file(path, variant="hv", threshold=0.0)
    x = np.zeros((small_cfg.rows, small_cfg.window_traces))
    assert always.decide(x, x).salient


def test_bad_windows_are_refused_with_the_expected_shape(gate):
    with pytest.raises(SaliencyInputError, match=r"expected shape \(32, 16\), got \(16, 32\)"):
        gate.decide(np.zeros((16, 32)), np.zeros((16, 32)))
    bad = np.zeros((32, 16))
    bad[3, 4] = np.nan
    with pytest.raises(SaliencyInputError, match="non-finite"):
        gate.decide(bad, np.zeros((32, 16)))
    with pytest.raises(SaliencyInputError, match="dtype"):
        gate.decide(np.zeros((32, 16), dtype=object), np.zeros((32, 16)))
