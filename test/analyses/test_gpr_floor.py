"""analyses/gpr_floor.py: the matched-filter SNR of a pair's block, its block-mean displacement, the wave-speed
floor, and its command line."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def floor(load_analysis):
    return load_analysis("gpr_floor")


def _truth(dist_m: np.ndarray, energy: np.ndarray) -> dict:
    return {"trace_t_ns": np.arange(dist_m.size, dtype=np.int64) * 50_000_000, "trace_abs_dist_m": dist_m,
            "trace_reflector_energy": energy, "noise_sigma_counts": np.float64(2.0)}


def test_a_pairs_snr_is_its_blocks_reflector_energy_over_the_noise_variance(floor):
    energy = np.zeros(200)
    energy[100:110] = 8.0  # ten traces of echo, 2 each in noise-variance units
    truth = _truth(np.arange(200) * 0.03, energy)
    t = truth["trace_t_ns"]
    snr = floor.pair_snr(truth, t[[80, 150]], t[[88, 158]], 32)  # blocks [48, 120) and [118, 190)
    assert snr == pytest.approx([20.0, 0.0])


def test_the_block_mean_displacement_is_exact_at_constant_speed_and_the_blocks_average_when_it_changes(floor):
    truth = _truth(np.arange(200) * 0.03, np.zeros(200))
    t = truth["trace_t_ns"]
    assert floor.block_mean_m(truth, t[[80]], t[[88]], 32) == pytest.approx([0.24])
    j = np.arange(200, dtype=float)
    truth = _truth(1e-5 * j**3, np.zeros(200))  # the speed changes along the block (not linearly)
    got = floor.block_mean_m(truth, t[[80]], t[[88]], 32)
    assert got == pytest.approx([(truth["trace_abs_dist_m"][120] - truth["trace_abs_dist_m"][48]) / 72 * 8])
    assert got != pytest.approx(truth["trace_abs_dist_m"][88] - truth["trace_abs_dist_m"][80])


def test_the_wave_speed_floor_is_the_distance_weighted_ratio_of_the_site_speed_to_the_local_one(floor):
    truth = _truth(np.arange(100) * 0.03, np.zeros(100))
    truth["trace_wave_speed_mpns"] = np.full(100, 0.11)
    assert floor.wave_speed_bias(truth, 0.10) == pytest.approx(0.10 / 0.11 - 1.0)
    truth["trace_wave_speed_mpns"] = np.where(np.arange(100) < 50, 0.09, 0.11)  # half the track each
    assert floor.wave_speed_bias(truth, 0.10) == pytest.approx((49 * 0.10 / 0.09 + 50 * 0.10 / 0.11) / 99 - 1.0)


def test_its_help_names_the_split_the_data_folder_and_the_empty_threshold(run_analysis):
    result = run_analysis("gpr_floor", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: gpr_floor.py" in result.stdout
    for option in ("--split {val,test}", "--data-dir", "--empty-snr", "--weights"):
        assert option in result.stdout
