"""`gpr-loc simulate`, run in-process through its own argument parser."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from bag_convert.csv_io import read_sequence
from bag_convert.errors import OutputExistsError
from gpr_common.errors import GprLocError
from gpr_loc.commands import simulate
from gpr_sim.errors import SimError
from gpr_sim.truth import load_truth, truth_path


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    simulate.add_arguments(parser)
    return simulate.main(parser.parse_args(argv))


def test_simulate_writes_a_sequence_folder_and_its_truth_sidecar(tmp_path: Path, capsys) -> None:
    argv = ["--site", "gates_g", "--seed", "4", "--duration", "8", "--out", str(tmp_path), "--no-progress"]
    assert run(argv) == 0
    folder = Path(capsys.readouterr().out.strip())
    assert folder.parent == tmp_path and folder.name.endswith("-gates_g-cmu-gpr")
    seq = read_sequence(folder)
    assert 150 <= len(seq.gpr) <= 160 and len(seq.imu) == 1600
    assert truth_path(folder).is_file() and load_truth(folder).seed == 4


def test_simulating_into_an_existing_sequence_needs_force_or_skip_existing(tmp_path: Path, capsys) -> None:
    args = ["--site", "nsh_h", "--seed", "1", "--duration", "3", "--out", str(tmp_path), "--no-progress"]
    run(args)
    first = capsys.readouterr().out.strip()
    with pytest.raises(OutputExistsError):
        run(args)
    assert run([*args, "--skip-existing"]) == 0
    assert capsys.readouterr().out.strip() == f"{first} (exists)"
    assert run([*args, "--force"]) == 0
    assert capsys.readouterr().out.strip() == first


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--site", "nsh_b"], "give --site and --seed"),
        (["--benchmark", "test", "--seed", "3"], "leave out --site and --seed"),
        (["--site", "nsh_b", "--seed", "-2"], "seed"),
        (["--site", "nsh_b", "--seed", "1", "--duration", "0.1"], "duration_s"),
    ],
)
def test_bad_requests_raise_gpr_loc_errors(tmp_path: Path, argv: list[str], message: str) -> None:
    with pytest.raises(GprLocError, match=message):
        run([*argv, "--out", str(tmp_path)])
    assert issubclass(SimError, GprLocError)


def test_an_unknown_site_is_refused_by_the_parser(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        run(["--site", "moon", "--seed", "1", "--out", str(tmp_path)])
