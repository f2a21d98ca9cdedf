"""`gpr-loc evaluate` on one short generated sequence, in-process: files, keys, tables, progress bar."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
import torch

from gpr_eval.config import REFERENCE_MODES
from gpr_loc.commands import evaluate

pytestmark = pytest.mark.slow


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    evaluate.add_arguments(parser)
    return evaluate.main(parser.parse_args(argv))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """A 30 s nsh_b sequence and seeded untrained weights (odometry, the four gates)."""
    from gpr_odom.model import GprOdomNet
    from gpr_odom.weights import save_weights as save_odom
    from gpr_saliency.config import VARIANTS, HvsModelConfig
    from gpr_saliency.model import HvsNet
    from gpr_saliency.weights import save_weights as save_gate
    from gpr_sim import SimConfig, simulate_to

    root = tmp_path_factory.mktemp("evaluate")
    before = torch.get_num_threads()
    torch.manual_seed(0)
    save_odom(root / "odomnet.pt", GprOdomNet(), {"variance_model": {"": [4e-4, 0.05]}, "git_commit": "test"})
    for variant in VARIANTS:
        save_gate(root / "gates" / f"{variant}.pt", HvsNet(HvsModelConfig(variant=variant)),
                  {"decision_threshold": 0.5, "git_commit": "test"})
    torch.set_num_threads(before)
    folder = simulate_to(root / "data", SimConfig(site="nsh_b", seed=3, duration_s=30.0))
    return folder, root / "odomnet.pt", root / "gates"


def test_evaluate_writes_results_report_and_plots_for_one_sequence(inputs, tmp_path: Path, capsys):
    folder, odom, gates = inputs
    out = tmp_path / "eval"
    assert run([str(folder), "--out", str(out), "--odom-weights", str(odom), "--saliency-weights-dir", str(gates),
                "--jobs", "1"]) == 0
    captured = capsys.readouterr()
    assert "sequences: 100%" in captured.err  # the progress bar over sequences
    assert "Table II" in captured.out and "| IMU & Wheel Encoder |" in captured.out
    doc = json.loads((out / "results.json").read_text())
    (seq,) = doc["sequences"]
    assert seq["name"] == folder.name and seq["site"] == "nsh_b" and seq["length_m"] > 5
    assert all(isinstance(seq[k][m], float) for k in ("ate_m", "ate_causal_m") for m in evaluate.MODES)
    assert set(doc["weighted_ate_m"]) == set(doc["displacement_rmse_cm"]) == set(doc["odometry_bias_pct"]) == {
        "nsh_b", "overall"}
    assert doc["timing"]["real_time_factor"] > 0 and doc["data"]["synthetic"] is True
    report = (out / "report.md").read_text()
    assert "## Table I" in report and "## Table II" in report and "precision / recall" in report
    for gate in ("hvs", "hv", "hs", "vs"):
        assert set(doc["classifier"][gate]) == {"nsh_b", "overall"}
    names = {p.name for p in (out / "plots").glob("*.png")}
    assert {f"trajectory_{folder.name}.png", f"ate_{folder.name}.png", f"pairs_{folder.name}.png",
            "weighted_ate.png"} <= names
    assert set(doc["plots"]) == {f"plots/{n}" for n in names}
    tum = out / "trajectories" / folder.name
    assert {p.name for p in tum.glob("*.tum")} == {"ground_truth.tum"} | {
        f"{m}_{kind}.tum" for m in evaluate.MODES + REFERENCE_MODES for kind in ("final", "published")}
    # the ceilings run by default, and Table II shows them with the share of their gain each mode captured
    assert doc["reference_modes"] == list(REFERENCE_MODES)
    assert all(isinstance(doc["weighted_ate_m"]["overall"][m], float) for m in REFERENCE_MODES)
    assert "| Ceiling: continuous fusion of exact GPR distances |" in captured.out
    assert set(doc["gain_captured"]["overall"]) == {"continuous", "intermittent", "oracle_gpr"}
    # the TUM files recompute Table II's ATE: evo gives the same number, to within what its nearest-stamp
    # association costs (the 5 Hz total station against 10 Hz keyframes: up to 50 ms, 2.5 cm at 0.5 m/s)
    from evo.core import metrics, sync
    from evo.tools import file_interface

    gt = file_interface.read_tum_trajectory_file(str(tum / "ground_truth.tum"))
    est = file_interface.read_tum_trajectory_file(str(tum / "continuous_final.tum"))
    gt, est = sync.associate_trajectories(gt, est, max_diff=0.06)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((gt, est))
    assert ape.get_statistic(metrics.StatisticsType.rmse) == pytest.approx(seq["ate_m"]["continuous"], abs=0.015)


def test_evaluate_without_weights_runs_imu_we_and_says_what_it_skipped(inputs, tmp_path: Path, capsys):
    folder, _, _ = inputs
    out = tmp_path / "bare"
    assert run([str(folder), "--out", str(out), "--odom-weights", str(tmp_path / "missing.pt"),
                "--saliency-weights-dir", str(tmp_path), "--no-plots", "--no-progress", "--modes", "imu_we",
                "continuous"]) == 0
    assert "the modes that need them are skipped" in capsys.readouterr().err
    (seq,) = json.loads((out / "results.json").read_text())["sequences"]
    assert isinstance(seq["ate_m"]["imu_we"], float)
    assert seq["ate_m"]["continuous"] is None and seq["ate_m"]["intermittent"] is None
    assert seq["skipped_modes"] == {"continuous": "no GPR-OdomNet weights"}
    assert isinstance(seq["ate_m"]["oracle_gpr"], float)  # the ceiling needs labels, not weights


def test_no_references_runs_the_asked_modes_only(inputs, tmp_path: Path):
    folder, _, _ = inputs
    out = tmp_path / "plain"
    assert run([str(folder), "--out", str(out), "--odom-weights", str(tmp_path / "missing.pt"),
                "--saliency-weights-dir", str(tmp_path), "--no-plots", "--no-progress", "--modes", "imu_we",
                "--no-references"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["reference_modes"] == [] and doc["sequences"][0]["ate_m"]["oracle_gpr"] is None


def test_evaluate_rewrites_only_the_readme_results_block_and_copies_a_trajectory_plot(inputs, tmp_path: Path):
    folder, odom, gates = inputs
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\nbefore\n\n{evaluate.README_BEGIN}\nold numbers\n{evaluate.README_END}\n\nafter\n")
    out = tmp_path / "eval"
    assert run([str(folder), "--out", str(out), "--odom-weights", str(odom), "--saliency-weights-dir", str(gates),
                "--jobs", "1", "--no-progress", "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("# title\n\nbefore\n\n") and text.endswith(f"{evaluate.README_END}\n\nafter\n")
    assert "old numbers" not in text
    doc = json.loads((out / "results.json").read_text())
    assert f"{doc['weighted_ate_m']['overall']['imu_we']:.3f}" in text
    assert "**Table I" in text and "**Table II" in text and "](docs/img/trajectory.png)" in text
    assert (tmp_path / "docs/img/trajectory.png").read_bytes() == (
        out / "plots" / f"trajectory_{folder.name}.png").read_bytes()


def test_evaluate_refuses_a_readme_without_the_results_block(inputs, tmp_path: Path):
    from gpr_eval.errors import ResultsError

    folder, odom, gates = inputs
    readme = tmp_path / "README.md"
    readme.write_text("# nothing generated here\n")
    with pytest.raises(ResultsError, match="no results block"):
        run([str(folder), "--out", str(tmp_path / "e"), "--modes", "imu_we", "--no-plots", "--no-progress",
             "--odom-weights", str(odom), "--saliency-weights-dir", str(gates), "--readme", str(readme)])


def test_per_site_takes_the_first_sequences_of_each_site_of_the_split_and_refuses_zero():
    from gpr_common.errors import ConfigError
    from gpr_sim.benchmark import load_benchmark

    parser = argparse.ArgumentParser()
    evaluate.add_arguments(parser)
    taken = evaluate.split_entries(parser.parse_args(["--split", "val", "--per-site", "3"]))
    every = load_benchmark().select(split="val")
    for site in ("gates_g", "nsh_b", "nsh_h"):
        assert [e for e in taken if e.site == site] == [e for e in every if e.site == site][:3]
    assert len(evaluate.split_entries(parser.parse_args(["--split", "val"]))) == len(every)
    with pytest.raises(ConfigError, match="--per-site 0: must be at least 1"):
        run(["--per-site", "0", "--no-progress"])
