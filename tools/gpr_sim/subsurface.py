"""The buried world of one (site, seed): reflectors in world coordinates (x, y, depth).

The floor is cut into 5 m tiles. Each tile's contents are drawn from its own random stream
(site, seed, tile index), so they do not depend on which part of the world a trajectory
visits, on the duration, or on the order of queries: revisiting a place finds the same
reflectors. A tile holds

- point diffractors (small voids, anchors, aggregate "clutter"): position, depth, signed amplitude;
- line reflectors (pipes, conduits) lying inside the tile: end points, depth, amplitude;
- for rebar sites, a rectangular rebar mat (top and bottom layers) with one spacing for the
  whole sequence (the building's standard) and per-slab offsets and small rotations.

Planar interfaces (slab bottom, subgrade) span the world with a gently undulating depth.
Amplitudes are relative (1 = a bar 0.1 m away, before attenuation); negative amplitudes are
reflections off faster or metallic material (polarity reversal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpr_sim.sites import SiteModel, SmoothField

TILE_M = 5.0
_TILE_OFFSET = 2**20


@dataclass(frozen=True, eq=False)
class Points:
    """Point diffractors: ``xy_m`` (P, 2), ``depth_m`` (P,), ``amp`` (P,) signed."""

    xy_m: np.ndarray
    depth_m: np.ndarray
    amp: np.ndarray

    @staticmethod
    def concat(parts: list[Points]) -> Points:
        if not parts:
            return Points(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
        return Points(
            np.concatenate([p.xy_m for p in parts]),
            np.concatenate([p.depth_m for p in parts]),
            np.concatenate([p.amp for p in parts]),
        )


@dataclass(frozen=True, eq=False)
class Lines:
    """Horizontal line reflectors: ``a_m`` and ``b_m`` (L, 2) end points, ``depth_m`` (L,), ``amp`` (L,)."""

    a_m: np.ndarray
    b_m: np.ndarray
    depth_m: np.ndarray
    amp: np.ndarray

    @staticmethod
    def concat(parts: list[Lines]) -> Lines:
        if not parts:
            z = np.zeros((0, 2))
            return Lines(z, z, np.zeros(0), np.zeros(0))
        return Lines(
            np.concatenate([p.a_m for p in parts]),
            np.concatenate([p.b_m for p in parts]),
            np.concatenate([p.depth_m for p in parts]),
            np.concatenate([p.amp for p in parts]),
        )


@dataclass(frozen=True)
class RebarMat:
    """A square rebar grid in one tile: bars along angle ``angle_rad`` and across it, ``spacing_m``
    apart, offset by ``offset_m`` from the tile corner; top mat at ``cover_m``, bottom mat at
    ``bottom_m`` (weaker by ``bottom_ratio``)."""

    spacing_m: float
    angle_rad: float
    offset_m: tuple[float, float]
    cover_m: float
    bottom_m: float
    amp: float
    bottom_ratio: float


@dataclass(frozen=True, eq=False)
class Tile:
    """The contents of one 5 m tile."""

    index: tuple[int, int]
    points: Points
    lines: Lines
    rebar: RebarMat | None


class Subsurface:
    """The reflectors of one (site, seed), generated tile by tile on demand (and cached)."""

    def __init__(self, model: SiteModel, seed: int) -> None:
        self.model = model
        self.seed = int(seed)
        rng = np.random.default_rng(np.random.SeedSequence([model.key, self.seed, 0x5B5]))
        lo, hi = model.rebar_spacing_m
        self.rebar_spacing_m = float(rng.uniform(lo, hi)) if model.rebar_tile_prob > 0 else float("nan")
        self.interface_depth_m = np.array([rng.uniform(d_lo, d_hi) for d_lo, d_hi, _ in model.interfaces])
        self.interface_coef = np.array([c for _, _, c in model.interfaces])
        self._undulation = [SmoothField(rng, n_waves=5, wavelengths_m=(2.0, 10.0)) for _ in model.interfaces]
        self.undulation_m = 0.015
        self._tiles: dict[tuple[int, int], Tile] = {}

    def tile(self, ix: int, iy: int) -> Tile:
        """The contents of tile (ix, iy), which covers [ix, ix+1) x [iy, iy+1) times TILE_M."""
        key = (int(ix), int(iy))
        if key not in self._tiles:
            self._tiles[key] = self._make_tile(*key)
        return self._tiles[key]

    def _make_tile(self, ix: int, iy: int) -> Tile:
        m = self.model
        seq = np.random.SeedSequence([m.key, self.seed, 1, ix + _TILE_OFFSET, iy + _TILE_OFFSET])
        rng = np.random.default_rng(seq)
        corner = np.array([ix * TILE_M, iy * TILE_M])
        area = TILE_M * TILE_M
        empty = rng.random() < m.empty_tile_prob

        n_pts = 0 if empty else rng.poisson(rng.uniform(*m.points_per_m2) * area)
        n_clut = 0 if empty else rng.poisson(m.clutter_per_m2 * area)
        xy = corner + rng.uniform(0.0, TILE_M, (n_pts + n_clut, 2))
        depth = np.concatenate(
            [rng.uniform(*m.point_depth_m, n_pts), rng.uniform(*m.clutter_depth_m, n_clut)]
        )
        mag = np.concatenate([rng.uniform(*m.point_amp, n_pts), rng.uniform(*m.clutter_amp, n_clut)])
        sign = np.where(rng.random(n_pts + n_clut) < 0.6, -1.0, 1.0)
        points = Points(xy, depth, sign * mag)

        n_pipes = 0 if empty else int(rng.integers(m.pipes_per_tile[0], m.pipes_per_tile[1] + 1))
        along_x = rng.random(n_pipes) < 0.5
        angle = np.where(along_x, 0.0, np.pi / 2) + rng.normal(0.0, np.radians(3.0), n_pipes)
        length = rng.uniform(1.5, 4.5, n_pipes)
        centre = corner + rng.uniform(0.0, TILE_M, (n_pipes, 2))
        half = 0.5 * length[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
        a = np.clip(centre - half, corner, corner + TILE_M)
        b = np.clip(centre + half, corner, corner + TILE_M)
        pipe_sign = np.where(rng.random(n_pipes) < 0.7, -1.0, 1.0)  # metal (reversed) or plastic/air
        pipe_depth = rng.uniform(*m.pipe_depth_m, n_pipes)
        lines = Lines(a, b, pipe_depth, pipe_sign * rng.uniform(*m.pipe_amp, n_pipes))

        rebar = None
        if rng.random() < m.rebar_tile_prob:
            s = self.rebar_spacing_m
            cover = float(rng.uniform(*m.rebar_cover_m))
            rebar = RebarMat(
                spacing_m=s,
                angle_rad=float(rng.normal(0.0, np.radians(0.5))),
                offset_m=(float(rng.uniform(0, s)), float(rng.uniform(0, s))),
                cover_m=cover,
                bottom_m=cover + float(rng.uniform(0.09, 0.14)),
                amp=float(rng.uniform(*m.rebar_amp)),
                bottom_ratio=float(rng.uniform(0.3, 0.5)),
            )
        return Tile((ix, iy), points, lines, rebar)

    def tiles_in(self, lo_xy: np.ndarray, hi_xy: np.ndarray) -> list[Tile]:
        """All tiles overlapping the box [lo_xy, hi_xy] (world metres), in index order."""
        i0, j0 = np.floor(np.asarray(lo_xy) / TILE_M).astype(int)
        i1, j1 = np.floor(np.asarray(hi_xy) / TILE_M).astype(int)
        return [self.tile(i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)]

    def interfaces_at(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Depths (N, I) of the planar interfaces below points (N,), and their coefficients (I,)."""
        if not self._undulation:
            return np.zeros((np.size(x_m), 0)), self.interface_coef
        pairs = zip(self.interface_depth_m, self._undulation, strict=True)
        d = np.stack([d0 + self.undulation_m * f(x_m, y_m) for d0, f in pairs], axis=-1)
        return d, self.interface_coef
