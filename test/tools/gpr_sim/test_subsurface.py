"""The buried world: fixed per (site, seed) in world coordinates; the material belongs to the site."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_sim.errors import SimError
from gpr_sim.sites import SITE_MODELS, WaveSpeedField, site_model
from gpr_sim.subsurface import TILE_M, Subsurface


def test_a_tile_does_not_depend_on_what_was_generated_before() -> None:
    model = site_model("nsh_h")
    a = Subsurface(model, 5)
    a.tiles_in(np.array([-30.0, -30.0]), np.array([30.0, 30.0]))
    b = Subsurface(model, 5)
    ta, tb = a.tile(2, -3), b.tile(2, -3)
    np.testing.assert_array_equal(ta.points.xy_m, tb.points.xy_m)
    np.testing.assert_array_equal(ta.points.amp, tb.points.amp)
    np.testing.assert_array_equal(ta.lines.a_m, tb.lines.a_m)


def test_reflectors_lie_inside_their_tile_in_world_coordinates() -> None:
    tile = Subsurface(site_model("nsh_h"), 1).tile(-2, 3)
    lo = np.array([-2, 3]) * TILE_M
    assert np.all((tile.points.xy_m >= lo) & (tile.points.xy_m < lo + TILE_M))
    assert np.all((tile.lines.a_m >= lo) & (tile.lines.b_m <= lo + TILE_M))


def test_the_seed_changes_the_reflectors() -> None:
    model = site_model("nsh_h")
    a, b = Subsurface(model, 1).tile(0, 0), Subsurface(model, 2).tile(0, 0)
    assert a.points.depth_m.size != b.points.depth_m.size or not np.allclose(a.points.xy_m, b.points.xy_m)


def test_each_site_has_its_own_mean_wave_speed_near_a_tenth_of_a_metre_per_ns() -> None:
    means = [m.wave_speed_mpns for m in SITE_MODELS.values()]
    assert all(0.08 < v < 0.13 for v in means)
    assert min(abs(a - b) for i, a in enumerate(means) for b in means[i + 1 :]) > 0.005


@pytest.mark.parametrize("site", ["gates_g", "nsh_b", "nsh_h"])
def test_the_wave_speed_varies_slowly_by_a_few_percent(site: str) -> None:
    field = WaveSpeedField(site_model(site))
    xy = np.random.default_rng(0).uniform(-100, 100, (20000, 2))
    v = field(xy[:, 0], xy[:, 1])
    rel = v / field.mean_mpns - 1.0
    assert np.max(np.abs(rel)) <= 0.03 + 1e-12
    assert np.std(rel) > 0.005
    step = field(xy[:, 0] + 0.1, xy[:, 1]) / v - 1.0
    assert np.max(np.abs(step)) < 0.002  # under 0.2 % per 10 cm: smooth along the track


def test_the_material_is_the_same_for_every_seed() -> None:
    # The field is built from the site alone; two builds agree everywhere.
    a, b = WaveSpeedField(site_model("nsh_b")), WaveSpeedField(site_model("nsh_b"))
    x = np.linspace(-50, 50, 101)
    np.testing.assert_array_equal(a(x, -x), b(x, -x))


def test_sites_differ_the_way_the_paper_describes() -> None:
    counts = {}
    for site in ("gates_g", "nsh_b", "nsh_h"):
        sub = Subsurface(site_model(site), 3)
        tiles = sub.tiles_in(np.array([0.0, 0.0]), np.array([59.0, 59.0]))
        counts[site] = (
            np.mean([t.points.depth_m.size == 0 for t in tiles]),
            np.mean([t.rebar is not None for t in tiles]),
            np.mean([t.points.depth_m.size for t in tiles]) / TILE_M**2,
        )
    assert counts["gates_g"][0] > 0.3  # long empty stretches
    assert counts["nsh_b"][1] > 0.6 and counts["gates_g"][1] == counts["nsh_h"][1] == 0.0  # rebar
    assert counts["nsh_h"][2] > 3 * counts["gates_g"][2] and counts["nsh_h"][2] > 3 * counts["nsh_b"][2]


def test_nsh_b_rebar_has_one_spacing_per_sequence_between_15_and_30_cm() -> None:
    spacings = set()
    for seed in range(6):
        sub = Subsurface(site_model("nsh_b"), seed)
        mats = [t.rebar for t in sub.tiles_in(np.zeros(2), np.full(2, 20.0)) if t.rebar is not None]
        assert {m.spacing_m for m in mats} == {sub.rebar_spacing_m}
        spacings.add(round(sub.rebar_spacing_m, 4))
        assert 0.15 <= sub.rebar_spacing_m <= 0.3
    assert len(spacings) == 6


def test_unknown_sites_are_an_error() -> None:
    with pytest.raises(SimError, match="unknown site"):
        site_model("moon")
