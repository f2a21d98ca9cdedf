"""`gpr-loc` lists its subcommands, and one that is not built yet says so and fails."""

from __future__ import annotations

import subprocess
import sys

from gpr_loc import cli


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gpr_loc.cli", *args], capture_output=True, text=True, timeout=60)


def test_help_lists_every_subcommand_of_the_design():
    result = run_cli("--help")
    assert result.returncode == 0
    for name in ("simulate", "site-stats", "plot-bscan", "bag-convert", "replay", "record", "launch",
                 "train", "evaluate", "bench"):
        assert f"  {name} " in result.stdout


def test_an_unknown_subcommand_exits_2_with_argparse_message():
    result = run_cli("frobnicate")
    assert result.returncode == 2
    assert "invalid choice: 'frobnicate'" in result.stderr


def test_a_subcommand_without_a_module_says_not_built_yet_and_exits_non_zero(monkeypatch, capsys):
    monkeypatch.setitem(cli.COMMANDS, "teleport", "move the robot instantly")
    assert cli.main(["teleport"]) == cli.EXIT_NOT_BUILT
    assert "gpr-loc teleport: not built yet" in capsys.readouterr().err


def test_every_built_subcommand_has_a_help_page():
    for name in cli.COMMANDS:
        result = run_cli(name, "--help")
        assert result.returncode in (0, cli.EXIT_NOT_BUILT), (name, result.stderr)
        if result.returncode == 0:
            assert f"usage: gpr-loc {name}" in result.stdout
