"""`gpr-loc calibrate scale-priors`: the wheel-scale filter's priors measured on two short generated sequences."""

from __future__ import annotations

import json
import math

import pytest

from gpr_fusion.config import FusionConfig
from gpr_loc import cli
from gpr_loc.commands import calibrate


def test_the_bias_is_signed_by_the_truth_and_the_share_and_rms_have_their_known_values():
    import numpy as np

    true = np.array([0.1, -0.2, 0.3])  # the middle pair backwards
    assert calibrate.scale_bias_pct(np.array([0.105, -0.21, 0.315]), true, np.ones(3, bool)) == pytest.approx(5.0)
    assert math.isnan(calibrate.scale_bias_pct(true, true, np.zeros(3, bool)))  # nothing kept: no bias
    assert calibrate.share(0.03, 0.03) == pytest.approx(0.5)
    assert calibrate.share(0.03, 0.0) == pytest.approx(1.0)
    assert math.isnan(calibrate.share(0.0, 0.0))
    assert calibrate.rms([3.0, -4.0, float("nan")]) == pytest.approx(math.sqrt(12.5))
    assert math.isnan(calibrate.rms([]))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Two 30 s nsh_b sequences and untrained GPR-OdomNet weights whose validation sequence is the second."""
    import torch

    from gpr_odom.model import GprOdomNet
    from gpr_odom.weights import save_weights
    from gpr_sim import SimConfig, simulate_to

    root = tmp_path_factory.mktemp("calibrate")
    folders = [simulate_to(root / "data", SimConfig(site="nsh_b", seed=s, duration_s=30.0)) for s in (5, 6)]
    torch.manual_seed(0)
    save_weights(root / "odom.pt", GprOdomNet(), {"data": {"validation_sequences": [folders[1].name]}})
    return root, folders


def test_the_wheel_prior_is_the_rms_of_the_generators_radius_errors_and_the_gpr_one_its_validation_bias(tiny, capsys):
    from gpr_sim import load_truth

    root, folders = tiny
    rc = cli.main(["calibrate", "scale-priors", "--data", str(root / "data"), "--weights", str(root / "odom.pt"),
                   "--no-progress"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert rc == 0
    got = json.loads(lines[-1])
    # the generator's wheel reads rolled / (1 + e): a scale bias of 1 / (1 + e) - 1 per sequence, slips aside
    radius = [1.0 / (1.0 + float(load_truth(f).wheel_scale_error)) - 1.0 for f in folders]
    assert got["wheel_scale_prior_sigma"] == pytest.approx(math.sqrt(sum(r * r for r in radius) / 2), abs=0.003)
    # one validation sequence: the GPR figure is the size of its bias on the gated pairs (its row, in %)
    row = next(line for line in lines if line.startswith(folders[1].name)).split()
    assert len(row) == 5 and len(next(line for line in lines if line.startswith(folders[0].name)).split()) == 2
    assert got["wheel_scale_gpr_bias_sigma"] == pytest.approx(abs(float(row[2])) / 100.0, abs=1e-4)
    sw, sg = got["wheel_scale_prior_sigma"], got["wheel_scale_gpr_bias_sigma"]
    assert any(line.startswith("measured:") and f"{calibrate.share(sw, sg):.2f} of the way" in line for line in lines)


def test_a_validation_sequence_missing_from_the_data_is_a_one_line_error(tiny, tmp_path, capsys):
    from gpr_odom.model import GprOdomNet
    from gpr_odom.weights import save_weights

    root, _ = tiny
    weights = tmp_path / "odom.pt"
    save_weights(weights, GprOdomNet(), {"data": {"validation_sequences": ["1600000000-000000000-nsh_h-cmu-gpr"]}})
    rc = cli.main(["calibrate", "scale-priors", "--data", str(root / "data"), "--weights", str(weights)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err == [f"gpr-loc calibrate: error: 1600000000-000000000-nsh_h-cmu-gpr: a validation sequence of the "
                   f"GPR-OdomNet weights {weights} is not among the 2 folders (1 missing)"]


def test_the_help_says_which_command_produced_the_shipped_priors(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["calibrate", "scale-priors", "--help"])
    assert exit_info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    d = FusionConfig()
    assert (f"The shipped defaults ({d.wheel_scale_prior_sigma:g} and {d.wheel_scale_gpr_bias_sigma:g}) are this "
            "command's figures with the shipped weights") in text
    assert "(`gpr-loc calibrate scale-priors`, no options), rounded to two decimals" in text


@pytest.mark.slow
def test_the_shipped_priors_are_what_the_command_measures_on_the_training_split_rounded(tmp_path, capsys):
    rc = cli.main(["calibrate", "scale-priors", "--data-dir", str(tmp_path), "--no-progress"])  # generates 216 x 80 s
    assert rc == 0
    got = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    d = FusionConfig()
    assert round(got["wheel_scale_prior_sigma"], 2) == d.wheel_scale_prior_sigma == 0.03
    assert round(got["wheel_scale_gpr_bias_sigma"], 2) == d.wheel_scale_gpr_bias_sigma == 0.05
