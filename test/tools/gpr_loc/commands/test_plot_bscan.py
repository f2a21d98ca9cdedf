"""`gpr-loc plot-bscan`, run in-process."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from bag_convert.errors import MissingFileError
from gpr_loc.commands import plot_bscan
from gpr_sim import SimConfig, simulate_to


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    plot_bscan.add_arguments(parser)
    return plot_bscan.main(parser.parse_args(argv))


def test_plot_bscan_writes_a_png(tmp_path: Path, capsys) -> None:
    folder = simulate_to(tmp_path, SimConfig(site="nsh_h", seed=3, duration_s=20.0))
    png = tmp_path / "pics" / "nsh_h.png"
    assert run([str(folder), "-o", str(png), "--excerpt-traces", "100"]) == 0
    assert capsys.readouterr().out.strip() == str(png)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_plot_bscan_of_a_missing_folder_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(MissingFileError):
        run([str(tmp_path / "nope"), "-o", str(tmp_path / "x.png")])
