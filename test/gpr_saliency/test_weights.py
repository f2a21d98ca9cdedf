"""Weights files: round trip, manifest, checksum, variant and threshold checks."""

from __future__ import annotations

import json

import pytest
import torch

from gpr_saliency.config import HvsModelConfig
from gpr_saliency.errors import SaliencyWeightsError
from gpr_saliency.model import HvsNet
from gpr_saliency.weights import FORMAT, load_weights, manifest_path, read_manifest, save_weights


def test_saved_weights_load_back_to_the_same_outputs_with_their_manifest(tmp_path, small_cfg, weights_writer):
    cfg = small_cfg.replace(variant="hs")
    path = weights_writer(tmp_path / "hs.pt", cfg, threshold=0.3, seed=5)
    torch.manual_seed(5)
    original = HvsNet(cfg).eval()
    loaded = load_weights(path, variant="hs")
    x = torch.randn(3, cfg.rows, cfg.window_traces)
    with torch.no_grad():
        torch.testing.assert_close(loaded.model(x, x.flip(-1)), original(x, x.flip(-1)))
    doc = read_manifest(path)
    assert doc["format"] == FORMAT and doc["variant"] == "hs" and doc["weights_file"] == "hs.pt"
    assert HvsModelConfig.from_mapping(doc["model_config"]) == cfg
    assert loaded.decision_threshold == 0.3
    assert loaded.model_id == f"hs:{doc['weights_sha256'][:8]}"
    assert not loaded.model.training


def test_a_changed_weights_file_fails_its_checksum(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "hvs.pt", small_cfg)
    path.write_bytes(path.read_bytes() + b"x")
    with pytest.raises(SaliencyWeightsError, match="does not match the manifest"):
        load_weights(path)


def test_asking_for_another_variant_than_the_file_holds_is_an_error(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "vs.pt", small_cfg.replace(variant="vs"))
    with pytest.raises(SaliencyWeightsError, match="holds HVS-Net variant 'vs', but 'hvs' was asked for"):
        load_weights(path, variant="hvs")


def test_a_manifest_without_a_valid_threshold_is_refused(tmp_path, small_cfg, weights_writer):
    with pytest.raises(SaliencyWeightsError, match="decision_threshold"):
        save_weights(tmp_path / "x.pt", HvsNet(small_cfg), {"decision_threshold": 1.5})
    path = weights_writer(tmp_path / "hvs.pt", small_cfg)
    doc = json.loads(manifest_path(path).read_text())
    doc["decision_threshold"] = "high"
    manifest_path(path).write_text(json.dumps(doc))
    with pytest.raises(SaliencyWeightsError, match="decision_threshold must be a number"):
        load_weights(path)


def test_missing_files_are_named(tmp_path, small_cfg, weights_writer):
    with pytest.raises(SaliencyWeightsError, match="weights file not found"):
        load_weights(tmp_path / "none.pt")
    path = weights_writer(tmp_path / "hvs.pt", small_cfg)
    manifest_path(path).unlink()
    with pytest.raises(SaliencyWeightsError, match="manifest not found"):
        load_weights(path)


def test_a_manifest_from_before_row_whitening_loads_a_model_without_it(tmp_path, small_cfg, weights_writer):
    plain = small_cfg.replace(whiten_rows=False)
    path = weights_writer(tmp_path / "hvs.pt", plain, seed=3)
    mpath = manifest_path(path)
    doc = json.loads(mpath.read_text())
    del doc["model_config"]["whiten_rows"]
    mpath.write_text(json.dumps(doc))
    assert load_weights(path, variant="hvs").model.cfg.whiten_rows is False
