"""analyses/gpr_floor.py: the wave-speed floor and the command line (the block's SNR and mean displacement:
test/tools/gpr_eval/test_ideal.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest


@pytest.fixture(scope="module")
def floor(load_analysis):
    return load_analysis("gpr_floor")


def _truth(dist_m: np.ndarray, wave_speed_mpns: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(trace_abs_dist_m=dist_m, trace_wave_speed_mpns=wave_speed_mpns)


def test_the_wave_speed_floor_is_the_distance_weighted_ratio_of_the_site_speed_to_the_local_one(floor):
    truth = _truth(np.arange(100) * 0.03, np.full(100, 0.11))
    assert floor.wave_speed_bias(truth, 0.10) == pytest.approx(0.10 / 0.11 - 1.0)
    truth = _truth(np.arange(100) * 0.03, np.where(np.arange(100) < 50, 0.09, 0.11))  # half the track each
    assert floor.wave_speed_bias(truth, 0.10) == pytest.approx((49 * 0.10 / 0.09 + 50 * 0.10 / 0.11) / 99 - 1.0)


def test_its_help_names_the_split_the_data_folder_and_the_empty_threshold(run_analysis):
    result = run_analysis("gpr_floor", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: gpr_floor.py" in result.stdout
    for option in ("--split {val,test}", "--data-dir", "--empty-snr", "--weights", "--saliency-weights-dir",
                   "--sigma-cm"):
        assert option in result.stdout


def test_the_noise_floor_of_the_scale_bias_is_the_mean_absolute_bias_of_an_unbiased_noisy_reader(floor):
    rng = np.random.default_rng(3)
    true = rng.uniform(0.05, 0.4, 300)
    seq = np.repeat(["a", "b", "c"], [40, 100, 160])
    sigma = 0.02
    biases = []
    for _ in range(4000):
        err = rng.normal(0.0, sigma, true.size)
        biases.append([np.sum(err[seq == s]) / np.sum(true[seq == s]) for s in ("a", "b", "c")])
    monte_carlo = float(np.mean(np.abs(biases)))
    assert floor.noise_bias_floor(true, seq, sigma) == pytest.approx(monte_carlo, rel=0.03)
    assert floor.noise_bias_floor(true, seq, 2 * sigma) == pytest.approx(2 * floor.noise_bias_floor(true, seq, sigma))
    assert floor.noise_bias_floor(true[seq == "c"], seq[seq == "c"], sigma) < floor.noise_bias_floor(
        true[seq == "a"], seq[seq == "a"], sigma)  # more pairs, smaller floor


def test_a_missing_gate_or_odometry_weights_file_is_one_line_and_exit_2(run_analysis, tmp_path):
    for args, named in ((("--saliency-weights-dir", str(tmp_path)), "hvs.pt"),
                        (("--weights", str(tmp_path / "odomnet.pt")), "odomnet.pt")):
        result = run_analysis("gpr_floor", *args)
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("gpr_floor: ") and named in lines[0], result.stderr
