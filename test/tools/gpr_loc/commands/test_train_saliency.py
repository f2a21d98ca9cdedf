"""`gpr-loc train saliency` end to end on short generated sequences, then `--report` on them."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import torch

from gpr_odom.model import GprOdomNet
from gpr_odom.weights import save_weights as save_odom_weights
from gpr_saliency.inference import SaliencyGate
from gpr_saliency.weights import read_manifest


@pytest.mark.slow
def test_training_writes_every_variant_with_its_threshold_and_the_report_prints_table_one(tmp_path):
    from gpr_sim import SimConfig, simulate_to

    data = tmp_path / "data"
    for site in ("gates_g", "nsh_b", "nsh_h"):
        for seed in (1, 2):
            simulate_to(data, SimConfig(site=site, seed=seed, duration_s=20.0))
    torch.manual_seed(0)
    odom = GprOdomNet()
    odom.set_label_stats(0.2, 0.1)
    odom_path = tmp_path / "odom.pt"
    save_odom_weights(odom_path, odom, {"variance_model": {"": [1e-4, 0.1]}, "git_commit": "test"})
    out = tmp_path / "w"
    common = [
        "--data",
        str(data),
        "--odom-weights",
        str(odom_path),
        "--weights-dir",
        str(out),
        "--variants",
        "hvs",
        "vs",
        "--no-progress",
        "--threads",
        "1",
    ]
    held_out = ["--labels", "held_out"]
    train = subprocess.run(
        [
            sys.executable,
            "-m",
            "gpr_loc.cli",
            "train",
            "saliency",
            *common,
            *held_out,
            "--epochs",
            "2",
            "--max-error",
            "0.05",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert train.returncode == 0, train.stderr + train.stdout
    assert "labels (held_out" in train.stdout
    for variant in ("hvs", "vs"):
        manifest = read_manifest(out / f"{variant}.pt")
        assert manifest["variant"] == variant and manifest["metrics"]["epochs_run"] <= 2
        assert 0.0 <= manifest["decision_threshold"] <= 1.0
        assert manifest["label_source"]["kind"] == "held_out"
        assert manifest["label_config"]["max_error_m"] == 0.05
        assert len(manifest["data"]["validation_sequences"]) == 3
        assert set(manifest["class_balance"]["train"]) == {"gates_g", "nsh_b", "nsh_h", "overall"}
        assert (
            SaliencyGate.from_file(out / f"{variant}.pt", variant=variant).threshold
            == manifest["decision_threshold"]
        )
    report_json = tmp_path / "report.json"
    report = subprocess.run(
        [
            sys.executable,
            "-m",
            "gpr_loc.cli",
            "train",
            "saliency",
            "--report",
            "--json",
            str(report_json),
            *common,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert report.returncode == 0, report.stderr + report.stdout
    assert "Table I" in report.stdout and "precision / recall" in report.stdout
    doc = json.loads(report_json.read_text())
    assert [row["group"] for row in doc["table_one"]] == ["gates_g", "nsh_b", "nsh_h", "overall"]
    assert set(doc["classifier"]) == {"hvs", "vs"}
    assert doc["table_one"][-1]["n_pairs"] == doc["class_balance"]["overall"]["n_pairs"]
