"""The model-based reader finds the distance per trace that focuses a block's diffraction hyperbolas."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_common.errors import ConfigError
from gpr_odom.errors import OdomInputError
from gpr_odom.focus import SITE_WAVE_SPEEDS_MPNS, FocusConfig, FocusReader, pair_block, read_pairs

WAVE_SPEED_MPNS = 0.104


@pytest.fixture(scope="module")
def reader() -> FocusReader:
    return FocusReader(FocusConfig(wave_speed_mpns=WAVE_SPEED_MPNS))


@pytest.mark.parametrize("delta_m", [0.02, 0.03, 0.04, 0.05])
def test_the_reader_recovers_the_distance_per_trace_of_point_reflectors_at_a_known_speed(
    reader, delta_m, point_reflectors
):
    rng = np.random.default_rng(11)
    readings = [reader.read(point_reflectors(rng, delta_m)) for _ in range(7)]
    ratios = np.array([r.peak_delta_m / delta_m for r in readings])
    assert all(r.read for r in readings)
    assert np.all(np.abs(ratios - 1.0) < 0.05), ratios
    # measured: the median is 0.5-2.6 % long (the kurtosis peak sits a little above the true curvature)
    assert abs(float(np.median(ratios)) - 1.0) < 0.03, ratios


def test_a_noise_only_block_is_not_read(reader):
    reading = reader.read(np.random.default_rng(2).normal(size=(201, 72)))
    assert not reading.read and reading.delta_m == 0.0
    assert reading.confidence < reader.cfg.confidence_floor
    assert reading.curve.shape == (reader.cfg.n_candidates,)


def test_a_standing_cart_is_not_read(reader, point_reflectors):
    rng = np.random.default_rng(4)
    block = np.repeat(point_reflectors(rng, 0.03, n_traces=1, noise=0.0), 72, axis=1)
    assert not reader.read(block + 0.05 * rng.normal(size=block.shape)).read


def test_a_wrong_wave_speed_scales_the_reading_one_to_one(point_reflectors):
    block = point_reflectors(np.random.default_rng(5), 0.03)
    right = FocusReader(FocusConfig(wave_speed_mpns=WAVE_SPEED_MPNS)).read(block).peak_delta_m
    fast = FocusReader(FocusConfig(wave_speed_mpns=1.1 * WAVE_SPEED_MPNS)).read(block).peak_delta_m
    assert fast / right == pytest.approx(1.1, rel=0.03)


def test_a_pair_block_is_prev_then_the_last_k_traces_of_curr():
    prev = np.arange(20.0).reshape(2, 10)
    curr = np.concatenate([prev[:, 3:], np.full((2, 3), -1.0)], axis=1)
    block = pair_block(prev, curr, 3)
    assert block.shape == (2, 13)
    np.testing.assert_array_equal(block[:, :10], prev)
    np.testing.assert_array_equal(block[:, 10:], -1.0)
    with pytest.raises(OdomInputError, match="step_traces 11"):
        pair_block(prev, curr, 11)
    with pytest.raises(OdomInputError, match="must be equal"):
        pair_block(prev, curr[:, :5], 3)


def test_reading_many_pairs_gives_each_pairs_distance_between_the_window_stamps(reader, point_reflectors):
    rng = np.random.default_rng(8)
    blocks = [point_reflectors(rng, d) for d in (0.03, 0.04)]
    prev = np.stack([b[:, :64] for b in blocks])
    curr = np.stack([b[:, 8:] for b in blocks])
    dist, conf = read_pairs(prev, curr, 8, reader.cfg)
    for i, b in enumerate(blocks):
        one = reader.read(b)
        assert dist[i] == pytest.approx(8 * one.delta_m) and conf[i] == pytest.approx(one.confidence)


def test_the_site_config_takes_the_sites_wave_speed_and_bad_ranges_are_refused():
    assert FocusConfig.for_site("nsh_b").wave_speed_mpns == SITE_WAVE_SPEEDS_MPNS["nsh_b"]
    assert FocusConfig.for_site(None).wave_speed_mpns == FocusConfig().wave_speed_mpns
    with pytest.raises(ConfigError, match="t_max_ns"):
        FocusConfig(t_min_ns=10.0, t_max_ns=5.0)
    with pytest.raises(ConfigError, match="beyond the window's last row"):
        FocusReader(FocusConfig(t_max_ns=60.0))
