"""`gpr-loc site-stats`, run in-process on small generated sequences."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import pytest

from bag_convert.errors import BadRowError
from gpr_loc.commands import site_stats
from gpr_sim import SimConfig, simulate_to


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    site_stats.add_arguments(parser)
    return site_stats.main(parser.parse_args(argv))


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    out = tmp_path_factory.mktemp("seqs")
    return [simulate_to(out, SimConfig(site=s, seed=2, duration_s=40.0)) for s in ("gates_g", "nsh_b")]


def test_site_stats_prints_a_row_per_sequence_and_per_site(
    folders: list[Path], capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    out_json = tmp_path / "stats.json"
    assert run([*map(str, folders), "--json", str(out_json), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].split()[:3] == ["sequence", "site", "traces"]
    for f in folders:
        assert f.name in text
    doc = json.loads(out_json.read_text())
    assert [s["site"] for s in doc["sequences"]] == ["gates_g", "nsh_b"]
    assert set(doc["sites"]) == {"gates_g", "nsh_b"}
    gates, nsh_b = doc["sites"]["gates_g"], doc["sites"]["nsh_b"]
    assert gates["sparse_fraction"] > nsh_b["sparse_fraction"]
    assert 0.15 <= nsh_b["acf_period_m"] <= 0.3


def test_site_stats_fails_on_a_bad_row_unless_told_to_skip_it(
    folders: list[Path], capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    copy = tmp_path / folders[1].name
    shutil.copytree(folders[1], copy)
    path = copy / "we_odom.csv"
    lines = path.read_text().split("\n")
    lines[5] = lines[5].split(",")[0] + ",oops"
    path.write_text("\n".join(lines))
    with pytest.raises(BadRowError, match="we_odom.csv:6: column 2"):
        run([str(copy), "--no-progress"])
    assert run([str(copy), "--skip-bad", "--no-progress"]) == 0
    assert "dropped 1 bad row(s): 1 in we_odom.csv" in capsys.readouterr().err
