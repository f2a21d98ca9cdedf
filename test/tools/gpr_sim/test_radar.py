"""Trace synthesis: hyperbolas at the right two-way times, footprint, polarisation, revisits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gpr_sim import radar
from gpr_sim.radar import TracePath, reflection_traces, synthesize
from gpr_sim.site_stats import noise_sigma
from gpr_sim.sites import site_model
from gpr_sim.subsurface import Lines, Points, Subsurface, Tile

V = 0.1


class OneReflector:
    """A subsurface with a single point or line and nothing else (duck-types Subsurface)."""

    def __init__(self, *, points: Points | None = None, lines: Lines | None = None) -> None:
        self.model = dataclasses.replace(site_model("nsh_h"), attenuation_npm=1.0)
        self._tile = Tile((0, 0), points or Points.concat([]), lines or Lines.concat([]), None)

    def tiles_in(self, lo, hi):  # noqa: ANN001, ANN201
        return [self._tile]

    def tile(self, ix, iy):  # noqa: ANN001, ANN201
        return self._tile

    def interfaces_at(self, x, y):  # noqa: ANN001, ANN201
        return np.zeros((np.size(x), 0)), np.zeros(0)


def along_x(x: np.ndarray, *, y: float = 0.0, yaw: float = 0.0) -> TracePath:
    n = x.size
    xy = np.stack([x, np.full(n, y)], axis=1)
    return TracePath(xy, np.full(n, yaw), np.full(n, V), np.full(n, radar.T_TX_NS))


def peak_time_ns(trace: np.ndarray) -> float:
    """Time of the largest |sample|, refined by a parabola through its neighbours."""
    i = int(np.argmax(np.abs(trace)))
    a, b, c = np.abs(trace[i - 1 : i + 2])
    return (i + 0.5 * (a - c) / (a - 2 * b + c)) * radar.DT_NS


def test_a_point_diffractor_draws_a_hyperbola_at_the_two_way_times() -> None:
    depth = 0.4
    sub = OneReflector(points=Points(np.array([[0.0, 0.0]]), np.array([depth]), np.array([1.0])))
    x = np.linspace(-0.6, 0.6, 121)
    refl, _ = reflection_traces(along_x(x), sub)
    half_sep = 0.5 * radar.ANTENNA_SEP_M
    for i in (60, 80, 100):  # x = 0, 0.2, 0.4 m
        expected = radar.T_TX_NS + 2 * np.sqrt(depth**2 + x[i] ** 2 + half_sep**2) / V
        assert peak_time_ns(refl[i]) == pytest.approx(expected, abs=0.03)
    energy = np.sum(refl**2, axis=1)
    assert np.argmax(energy) == 60
    assert energy[100] < energy[80] < energy[60]


def test_reflectors_beyond_reach_contribute_nothing() -> None:
    far = np.array([[0.0, radar.R_SEARCH_M + 0.1]])
    sub = OneReflector(points=Points(far, np.array([0.2]), np.array([1.0])))
    refl, _ = reflection_traces(along_x(np.linspace(-1, 1, 21)), sub)
    assert not np.any(refl)


def test_a_bar_across_the_direction_of_travel_echoes_stronger_than_one_along_it() -> None:
    def bar(a: list[float], b: list[float]) -> OneReflector:
        return OneReflector(lines=Lines(np.array([a]), np.array([b]), np.array([0.1]), np.array([-1.0])))

    across, along = bar([0.0, -2.0], [0.0, 2.0]), bar([-2.0, 0.0], [2.0, 0.0])
    path = along_x(np.array([0.0]))
    r_across, _ = reflection_traces(path, across)
    r_along, _ = reflection_traces(path, along)
    ratio = np.max(np.abs(r_along)) / np.max(np.abs(r_across))
    assert ratio == pytest.approx(radar.POL_FLOOR, rel=1e-6)


def test_revisiting_a_place_in_either_direction_gives_the_same_echoes() -> None:
    sub = Subsurface(site_model("nsh_b"), 2)
    x = np.linspace(1.0, 4.0, 60)
    forward, _ = reflection_traces(along_x(x, y=1.3), sub)
    later = Subsurface(site_model("nsh_b"), 2)  # a fresh world: nothing cached
    backward, _ = reflection_traces(along_x(x[::-1], y=1.3, yaw=np.pi), later)
    np.testing.assert_allclose(backward[::-1], forward, rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(forward)) > 500


def test_raw_traces_are_int16_with_the_direct_wave_first_and_the_site_noise() -> None:
    sub = Subsurface(site_model("gates_g"), 1)
    n = 400
    x = np.linspace(0.0, 20.0, n)
    t_s = np.arange(n) * 0.05
    path = along_x(x)
    traces = synthesize(path, sub, np.random.default_rng(0), t_s)
    assert traces.counts.dtype == np.int16 and traces.counts.shape == (n, 201)
    mean = np.mean(traces.counts.astype(float), axis=0)
    peak = np.argmax(np.abs(mean - np.median(mean))) * radar.DT_NS
    assert radar.T_TX_NS < peak < radar.T_TX_NS + 2.0
    late = traces.counts[:, 120:].astype(float)
    assert noise_sigma(late) == pytest.approx(sub.model.noise_counts, rel=0.08)
    assert traces.reflector_energy.shape == (n,) and np.all(traces.reflector_energy >= 0)


def test_the_ricker_wavelet_peaks_at_one_and_has_zero_mean() -> None:
    t = np.arange(-10, 10, 0.01)
    w = radar.ricker(t)
    assert w.max() == pytest.approx(1.0) and t[np.argmax(w)] == pytest.approx(0.0, abs=0.01)
    assert abs(np.sum(w) * 0.01) < 1e-6
