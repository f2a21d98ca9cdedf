"""The three CMU-GPR sites as the generator models them: material and subsurface statistics.

A site's material (mean wave speed, its slow spatial variation, attenuation) belongs to the
site and does not change with the seed; the seed draws the reflector layout, depths and
strengths from the site's ranges, the trajectory and the sensor noise.

- ``gates_g`` (parking garage): sparse, weak reflections, long empty stretches.
- ``nsh_b`` (basement): dense rebar mats with a clear along-track period (0.15-0.3 m).
- ``nsh_h`` (factory floor): many distinct reflectors at varied depths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpr_sim.errors import SimError


@dataclass(frozen=True)
class SiteModel:
    """Material and subsurface statistics of one site. Ranges are (lo, hi) of uniform draws.

    Amplitudes are relative: 1.0 is a strong reflector (a bar) seen 0.1 m away, before
    attenuation; depths are below the floor surface.
    """

    name: str
    key: int
    wave_speed_mpns: float
    wave_speed_variation: float
    attenuation_npm: float
    noise_counts: float
    empty_tile_prob: float
    points_per_m2: tuple[float, float]
    point_depth_m: tuple[float, float]
    point_amp: tuple[float, float]
    clutter_per_m2: float
    clutter_depth_m: tuple[float, float]
    clutter_amp: tuple[float, float]
    pipes_per_tile: tuple[int, int]
    pipe_depth_m: tuple[float, float]
    pipe_amp: tuple[float, float]
    rebar_tile_prob: float
    rebar_spacing_m: tuple[float, float]
    rebar_cover_m: tuple[float, float]
    rebar_amp: tuple[float, float]
    interfaces: tuple[tuple[float, float, float], ...]
    """Planar interfaces: (depth lo, depth hi, signed reflection coefficient)."""


SITE_MODELS: dict[str, SiteModel] = {
    "gates_g": SiteModel(
        name="gates_g",
        key=11,
        wave_speed_mpns=0.112,
        wave_speed_variation=0.03,
        attenuation_npm=2.0,
        noise_counts=35.0,
        empty_tile_prob=0.4,
        points_per_m2=(2.0, 3.5),
        point_depth_m=(0.08, 0.6),
        point_amp=(0.25, 0.8),
        clutter_per_m2=0.3,
        clutter_depth_m=(0.1, 0.6),
        clutter_amp=(0.01, 0.03),
        pipes_per_tile=(0, 2),
        pipe_depth_m=(0.15, 0.6),
        pipe_amp=(0.2, 0.5),
        rebar_tile_prob=0.0,
        rebar_spacing_m=(0.3, 0.3),
        rebar_cover_m=(0.1, 0.1),
        rebar_amp=(0.0, 0.0),
        interfaces=((0.22, 0.3, 0.25), (0.8, 1.1, 0.15)),
    ),
    "nsh_b": SiteModel(
        name="nsh_b",
        key=23,
        wave_speed_mpns=0.096,
        wave_speed_variation=0.03,
        attenuation_npm=3.0,
        noise_counts=30.0,
        empty_tile_prob=0.0,
        points_per_m2=(0.05, 0.25),
        point_depth_m=(0.2, 1.0),
        point_amp=(0.15, 0.4),
        clutter_per_m2=0.5,
        clutter_depth_m=(0.1, 0.8),
        clutter_amp=(0.02, 0.05),
        pipes_per_tile=(0, 1),
        pipe_depth_m=(0.25, 0.8),
        pipe_amp=(0.3, 0.7),
        rebar_tile_prob=0.8,
        rebar_spacing_m=(0.15, 0.3),
        rebar_cover_m=(0.07, 0.11),
        rebar_amp=(0.7, 1.1),
        interfaces=((0.2, 0.28, 0.3), (0.7, 1.0, 0.15)),
    ),
    "nsh_h": SiteModel(
        name="nsh_h",
        key=37,
        wave_speed_mpns=0.104,
        wave_speed_variation=0.03,
        attenuation_npm=1.5,
        noise_counts=25.0,
        empty_tile_prob=0.0,
        points_per_m2=(7.0, 10.0),
        point_depth_m=(0.05, 1.0),
        point_amp=(0.5, 1.5),
        clutter_per_m2=10.0,
        clutter_depth_m=(0.05, 0.8),
        clutter_amp=(0.05, 0.15),
        pipes_per_tile=(2, 4),
        pipe_depth_m=(0.1, 0.9),
        pipe_amp=(0.4, 1.0),
        rebar_tile_prob=0.0,
        rebar_spacing_m=(0.3, 0.3),
        rebar_cover_m=(0.1, 0.1),
        rebar_amp=(0.0, 0.0),
        interfaces=((0.28, 0.34, 0.3), (0.9, 1.2, 0.2)),
    ),
}


def site_model(site: str) -> SiteModel:
    """The model of ``site``; SimError for a site the generator does not know."""
    try:
        return SITE_MODELS[site]
    except KeyError:
        raise SimError(f"unknown site {site!r} (known: {', '.join(SITE_MODELS)})") from None


class SmoothField:
    """A smooth 2-D random field in [-1, 1]: a normalised sum of random plane cosines.

    ``wavelengths_m`` bounds the spatial scales; evaluation is exact at any point, so the
    field is the same wherever and whenever it is sampled.
    """

    def __init__(self, rng: np.random.Generator, *, n_waves: int, wavelengths_m: tuple[float, float]) -> None:
        lam = rng.uniform(*wavelengths_m, n_waves)
        ang = rng.uniform(0.0, 2 * np.pi, n_waves)
        self.k = (2 * np.pi / lam)[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)  # (n, 2)
        self.phase = rng.uniform(0.0, 2 * np.pi, n_waves)
        amp = rng.uniform(0.5, 1.0, n_waves)
        self.amp = amp / amp.sum()

    def __call__(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Field values at points (any matching shapes), in [-1, 1]."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        arg = x[..., None] * self.k[:, 0] + y[..., None] * self.k[:, 1] + self.phase
        return np.cos(arg) @ self.amp


class WaveSpeedField:
    """The site's material: wave speed (m/ns) at world points, fixed per site for every seed.

    ``mean_mpns`` is the site's mean; the field varies slowly (wavelengths 12-50 m) by at
    most ``variation`` (a fraction) around it.
    """

    def __init__(self, model: SiteModel) -> None:
        rng = np.random.default_rng(np.random.SeedSequence([model.key, 0xA7E]))
        self.mean_mpns = model.wave_speed_mpns
        self.variation = model.wave_speed_variation
        self._field = SmoothField(rng, n_waves=6, wavelengths_m=(12.0, 50.0))

    def __call__(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Wave speed in m/ns at world points (any matching shapes)."""
        return self.mean_mpns * (1.0 + self.variation * self._field(x_m, y_m))
