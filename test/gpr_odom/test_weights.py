"""Weights round trip with their manifest, and one-line errors naming the file for every bad case."""

from __future__ import annotations

import json

import pytest
import torch

from gpr_odom.errors import WeightsError
from gpr_odom.model import GprOdomNet
from gpr_odom.weights import load_weights, manifest_path, sha256_file, shipped_weights_path


def test_saved_weights_load_into_a_model_with_the_same_outputs_and_manifest(
    tmp_path, small_cfg, weights_writer
):
    path = weights_writer(tmp_path / "m.pt", small_cfg, seed=3)
    torch.manual_seed(3)
    original = GprOdomNet(small_cfg)
    original.set_label_stats(0.2, 0.1)
    original.eval()
    loaded = load_weights(path)
    x = torch.randn(2, small_cfg.rows, small_cfg.window_traces)
    with torch.no_grad():
        torch.testing.assert_close(loaded.model(x, x.flip(-1)), original(x, x.flip(-1)))
    doc = json.loads(manifest_path(path).read_text())
    assert doc["weights_sha256"] == sha256_file(path) == loaded.sha256
    assert doc["model_config"]["channels"] == [4, 8, 8, 8]
    assert doc["git_commit"] == "test" and doc["variance_model"][""] == [4e-4, 0.05]
    assert not loaded.model.training


def test_the_shipped_weights_load_and_their_manifest_names_the_training_data():
    loaded = load_weights(shipped_weights_path())
    assert loaded.path.stat().st_size < 5_000_000
    assert loaded.manifest["data"]["sequences"] and loaded.manifest["metrics"]["val_rmse_m"] > 0
    assert set(loaded.manifest["variance_model"]) >= {"", "gates_g", "nsh_b", "nsh_h"}


def one_line_error(path) -> str:
    with pytest.raises(WeightsError) as info:
        load_weights(path)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_a_missing_weights_file_is_named(tmp_path):
    assert one_line_error(tmp_path / "nope.pt") == f"{tmp_path / 'nope.pt'}: weights file not found"


def test_a_missing_or_broken_manifest_is_named(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    mpath = manifest_path(path)
    mpath.write_text("{not json")
    assert one_line_error(path).startswith(f"{mpath}: manifest is not valid JSON")
    mpath.write_text(json.dumps({"format": "gpr_odom.weights/1"}))
    assert "manifest lacks model_config" in one_line_error(path)
    mpath.unlink()
    assert one_line_error(path).startswith(f"{mpath}: manifest not found")


def test_a_changed_weights_file_fails_the_checksum(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    message = one_line_error(path)
    assert message.startswith(f"{path}: sha256") and "does not match the manifest" in message


def resign(path) -> None:
    """Make the manifest's checksum match the file again (to reach the checks behind it)."""
    mpath = manifest_path(path)
    doc = json.loads(mpath.read_text())
    doc["weights_sha256"] = sha256_file(path)
    mpath.write_text(json.dumps(doc))


def test_a_file_that_is_not_a_torch_archive_is_corrupt(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    path.write_bytes(b"definitely not a zip archive")
    resign(path)
    assert one_line_error(path).startswith(f"{path}: not a loadable weights file")


def test_a_pickled_object_is_refused_by_weights_only_loading(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    torch.save({"model": GprOdomNet(small_cfg)}, path)
    resign(path)
    assert one_line_error(path).startswith(f"{path}: not a loadable weights file")


def test_tensors_that_do_not_fit_the_manifests_config_are_a_mismatch(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    mpath = manifest_path(path)
    doc = json.loads(mpath.read_text())
    doc["model_config"]["channels"] = [4, 8, 8, 16]
    mpath.write_text(json.dumps(doc))
    message = one_line_error(path)
    assert message.startswith(f"{path}: tensors do not fit the manifest's model config")
    assert "size mismatch" in message


def test_a_bad_model_config_in_the_manifest_is_named(tmp_path, small_cfg, weights_writer):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    mpath = manifest_path(path)
    doc = json.loads(mpath.read_text())
    doc["model_config"]["dropout"] = 2.0
    mpath.write_text(json.dumps(doc))
    message = one_line_error(path)
    assert message.startswith(f"{mpath}: bad model_config") and "dropout" in message


def test_a_manifest_from_before_row_whitening_loads_a_model_without_row_weights(tmp_path, small_cfg, weights_writer):
    plain = type(small_cfg).from_mapping({**small_cfg.to_mapping(), "whiten_rows": False})
    path = weights_writer(tmp_path / "m.pt", plain)
    mpath = manifest_path(path)
    doc = json.loads(mpath.read_text())
    del doc["model_config"]["whiten_rows"]
    mpath.write_text(json.dumps(doc))
    loaded = load_weights(path)
    assert loaded.model.cfg.whiten_rows is False and "row_weight" not in loaded.model.state_dict()


def test_a_manifest_from_before_the_mirror_average_loads_a_model_that_reads_each_pair_once(
    tmp_path, small_cfg, weights_writer
):
    path = weights_writer(tmp_path / "m.pt", small_cfg)
    assert load_weights(path).model.cfg.mirror_average is True
    mpath = manifest_path(path)
    doc = json.loads(mpath.read_text())
    del doc["model_config"]["mirror_average"]
    mpath.write_text(json.dumps(doc))
    assert load_weights(path).model.cfg.mirror_average is False
