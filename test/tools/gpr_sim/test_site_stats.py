"""Site statistics from the CSV data alone: the three sites differ the way the paper describes."""

from __future__ import annotations

import numpy as np
import pytest

from bag_convert.tables import CmuGprSequence, GprTable, ImuTable, TotalStationTable, WheelTable
from gpr_sim import SimConfig, simulate
from gpr_sim.site_stats import (
    acf_peak,
    along_track_acf,
    moving_traces,
    noise_sigma,
    sec_gain,
    sequence_stats,
    site_summary,
    travelled_distance_m,
)

T0 = 1_700_000_000 * 10**9


def test_noise_sigma_measures_white_noise_under_strong_band_limited_echoes() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(175) * 0.2
    echo = 5000 * np.cos(2 * np.pi * 0.5 * (t - 3.0)) * np.exp(-(((t - 3.0) / 0.8) ** 2))
    x = echo + rng.normal(0, 30.0, (500, 175))
    assert noise_sigma(x) == pytest.approx(30.0, rel=0.05)


def test_the_acf_peak_finds_the_period_of_a_periodic_track() -> None:
    d = np.cumsum(np.random.default_rng(1).uniform(0.01, 0.04, 3000))
    x = np.cos(2 * np.pi * d / 0.23)[:, None] * np.hanning(40)[None, :]
    lags, acf = along_track_acf(x, d)
    period, peak = acf_peak(lags, acf)
    assert period == pytest.approx(0.23, abs=0.011) and peak > 0.8


def test_noise_alone_has_no_acf_period() -> None:
    x = np.random.default_rng(2).normal(size=(2000, 50))
    d = np.arange(2000) * 0.03
    _, peak = acf_peak(*along_track_acf(x, d))
    assert peak < 0.1


def _ts_only_sequence(t_ns: np.ndarray, pos_m: np.ndarray) -> CmuGprSequence:
    n = 3
    tt = T0 + np.arange(n)
    return CmuGprSequence(
        name=f"{T0 // 10**9}-0-nsh_b-cmu-gpr", site="nsh_b",
        gpr=GprTable(tt, np.zeros((n, 201))),
        imu=ImuTable(tt, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 4))),
        wheel=WheelTable(tt, np.zeros(n)),
        total_station=TotalStationTable(t_ns, pos_m),
    )


def test_total_station_noise_does_not_add_distance_while_standing() -> None:
    rng = np.random.default_rng(3)
    t = T0 + np.arange(200) * 200_000_000
    x = np.where(np.arange(200) < 100, 0.0, (np.arange(200) - 100) * 0.1)  # stand 20 s, then 1 m per 2 s
    pos = np.stack([x, np.zeros(200), np.ones(200)], axis=1) + rng.normal(0, 0.002, (200, 3))
    dist, used = travelled_distance_m(_ts_only_sequence(t, pos), t, source="ts")
    assert used == "ts"
    assert dist[99] < 0.06
    assert dist[-1] == pytest.approx(9.9, abs=0.06)


def test_moving_traces_skip_the_repeats_of_a_standing_cart() -> None:
    dist = np.array([0.0, 0.0, 0.001, 0.004, 0.006, 0.006, 0.02])
    np.testing.assert_array_equal(moving_traces(dist), [0, 4, 6])


def test_the_sec_gain_is_flat_after_its_threshold() -> None:
    g = sec_gain(201, 0.03, 0.7, 80)
    assert g[0] == 1.0 and np.all(np.diff(g[:81]) > 0) and np.all(g[80:] == g[80])


@pytest.fixture(scope="module")
def stats_per_site() -> dict:
    out = {}
    for site in ("gates_g", "nsh_b", "nsh_h"):
        sim = simulate(SimConfig(site=site, seed=21, duration_s=120.0))
        out[site] = (sequence_stats(sim.sequence), sim.truth)
    return out


def test_gates_g_is_the_most_feature_sparse_site_and_nsh_h_the_least(stats_per_site: dict) -> None:
    sparse = {site: s.sparse_fraction for site, (s, _) in stats_per_site.items()}
    assert sparse["gates_g"] > 0.5
    assert sparse["gates_g"] > sparse["nsh_b"] > sparse["nsh_h"]
    assert sparse["nsh_h"] < 0.05


def test_nsh_b_shows_its_rebar_period_and_the_other_sites_none(stats_per_site: dict) -> None:
    nsh_b, truth = stats_per_site["nsh_b"]
    assert nsh_b.acf_period_m == pytest.approx(truth.rebar_spacing_m, rel=0.08)
    assert nsh_b.acf_peak > 0.4
    for site in ("gates_g", "nsh_h"):
        assert stats_per_site[site][0].acf_peak < 0.2


def test_the_statistics_use_the_total_station_distance_and_measure_the_noise(stats_per_site: dict) -> None:
    for site, (s, truth) in stats_per_site.items():
        assert s.distance_source == "ts"
        assert s.length_m == pytest.approx(truth.trace_abs_dist_m[-1] - truth.trace_abs_dist_m[0], rel=0.02)
        assert s.noise_counts == pytest.approx(truth.noise_sigma_counts, rel=0.1), site


def test_the_site_summary_weights_sequences_by_their_windows(stats_per_site: dict) -> None:
    stats = [s for s, _ in stats_per_site.values()]
    summary = site_summary(stats + stats[:1])
    assert summary["gates_g"]["sequences"] == 2.0
    assert summary["nsh_b"]["sparse_fraction"] == pytest.approx(stats[1].sparse_fraction)
