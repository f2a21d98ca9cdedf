"""analyses/odom_runs.py: its help, missing weights, and the agreement of two runs' per-sequence biases."""

from __future__ import annotations

import math

import pytest


def test_its_help_names_both_weights_the_split_and_the_gate(run_analysis):
    result = run_analysis("odom_runs", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: python analyses/odom_runs.py" in result.stdout
    for option in ("--weights A B", "--split {val,test}", "--saliency-weights-dir DIR", "--data-dir DIR"):
        assert option in result.stdout


def test_missing_weights_are_one_line_and_exit_2(run_analysis, tmp_path):
    result = run_analysis("odom_runs", "--weights", str(tmp_path / "a.pt"), str(tmp_path / "b.pt"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("odom_runs: ") and "a.pt" in lines[0], result.stderr


def test_two_runs_agree_by_the_correlation_of_the_sequences_they_share(load_analysis):
    agreement = load_analysis("odom_runs").run_agreement
    a = {"s1": 0.01, "s2": -0.02, "s3": 0.03, "s4": 0.0}
    assert agreement(a, dict(a)) == pytest.approx(1.0)
    assert agreement(a, {k: -2 * v + 0.01 for k, v in a.items()}) == pytest.approx(-1.0)
    assert agreement(a, {**{k: v for k, v in a.items() if k != "s4"}, "other": 5.0}) == pytest.approx(1.0)
    assert math.isnan(agreement(a, {"s1": 0.01, "s2": 0.02}))  # fewer than three shared sequences
    assert math.isnan(agreement(a, dict.fromkeys(a, 0.01)))  # one of them does not vary
