"""Noggin-500-like GPR traces from the antenna's path over a `Subsurface`.

A trace has 201 samples 0.2 ns apart. It is the sum of

- 500 MHz Ricker wavelets at two-way times ``t_tx + 2 sqrt(d^2 + r^2 + (sep/2)^2) / v`` for
  every reflector within reach (``r`` is the horizontal distance to the reflector or to the
  closest point of a line, ``v`` the local wave speed), weighted by the antenna's beam
  pattern ``exp(-(theta/55deg)^2)``, spherical spreading ``0.1 m / R``, two-way attenuation
  ``exp(-2 alpha R)`` and, for lines, the antenna polarisation (strongest for bars across the
  direction of travel);
- the specular reflections of the planar interfaces;
- the direct air wave and ground wave, the system's ringing (identical on every trace),
  a slowly drifting DC level and "wow", white noise and int16 quantisation.

Time zero drifts slowly by a few tens of picoseconds, as real systems do with temperature.
Only reflectors within 1.5 m of the antenna are visited (a k-d tree finds them) and
contributions below a hundredth of a count are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bag_convert.schema import SAMPLE_INTERVAL_PS, SAMPLES_PER_TRACE
from gpr_sim.processes import ou_process
from gpr_sim.subsurface import TILE_M, Lines, Points, Subsurface

DT_NS = SAMPLE_INTERVAL_PS / 1000.0
T_NS = np.arange(SAMPLES_PER_TRACE) * DT_NS
RICKER_GHZ = 0.5
T_TX_NS = 2.6
ANTENNA_SEP_M = 0.15
C_AIR_MPNS = 0.2998
A_REF_COUNTS = 8000.0
R_REF_M = 0.1
BEAM_HALF_RAD = np.radians(55.0)
R_SEARCH_M = 1.5
POL_FLOOR = 0.15
A_AIR_COUNTS = 12000.0
A_GROUND_COUNTS = -7000.0
RINGING = ((350.0, 0.75, 9.0, 0.3), (220.0, 0.42, 14.0, 1.1), (120.0, 1.1, 6.0, 2.0))
"""System ringing: (amplitude counts, frequency GHz, decay ns, phase rad) per mode."""
_OFFSETS = np.arange(-11, 13)
_BLOCK = 512


def ricker(t_ns: np.ndarray, f_ghz: float = RICKER_GHZ) -> np.ndarray:
    """The Ricker wavelet (peak 1 at t = 0) at times ``t_ns`` (any shape)."""
    a = (np.pi * f_ghz * t_ns) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


@dataclass(frozen=True, eq=False)
class TracePath:
    """Where each of K traces is taken: ``xy_m`` (K, 2) antenna centre, ``yaw_rad`` (K,) heading,
    ``wave_speed_mpns`` (K,) local wave speed, ``t_tx_ns`` (K,) time zero within the trace."""

    xy_m: np.ndarray
    yaw_rad: np.ndarray
    wave_speed_mpns: np.ndarray
    t_tx_ns: np.ndarray


def _accumulate(k: np.ndarray, tau_ns: np.ndarray, amp: np.ndarray, n_traces: int) -> np.ndarray:
    """Sum Ricker wavelets of amplitude ``amp`` at times ``tau_ns`` into traces ``k``: (n_traces, 201)."""
    if k.size == 0:
        return np.zeros((n_traces, SAMPLES_PER_TRACE))
    n = np.floor(tau_ns / DT_NS).astype(np.int64)[:, None] + _OFFSETS
    val = amp[:, None] * ricker(n * DT_NS - tau_ns[:, None])
    ok = (n >= 0) & (n < SAMPLES_PER_TRACE)
    flat = (k[:, None] * SAMPLES_PER_TRACE + n)[ok]
    out = np.bincount(flat, weights=val[ok], minlength=n_traces * SAMPLES_PER_TRACE)
    return out.reshape(n_traces, SAMPLES_PER_TRACE)


def _echo(r_h: np.ndarray, depth: np.ndarray, amp: np.ndarray, v: np.ndarray, alpha: float):
    """Two-way time offset (ns) and amplitude (counts) of reflectors at horizontal distance r_h."""
    R = np.sqrt(depth**2 + r_h**2 + (0.5 * ANTENNA_SEP_M) ** 2)
    beam = np.exp(-((np.arctan2(r_h, depth) / BEAM_HALF_RAD) ** 2))
    a = A_REF_COUNTS * amp * beam * np.exp(-2.0 * alpha * R) * (R_REF_M / np.maximum(R, R_REF_M))
    return 2.0 * R / v, a


def _point_echoes(path: TracePath, pts: Points, alpha: float, floor: float):
    if pts.depth_m.size == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
    pairs = cKDTree(path.xy_m).sparse_distance_matrix(cKDTree(pts.xy_m), R_SEARCH_M, output_type="ndarray")
    k, j, r = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64), pairs["v"]
    dt, a = _echo(r, pts.depth_m[j], pts.amp[j], path.wave_speed_mpns[k], alpha)
    keep = np.abs(a) > floor
    return k[keep], path.t_tx_ns[k[keep]] + dt[keep], a[keep]


def _antenna_axis(yaw: np.ndarray) -> np.ndarray:
    return np.stack([-np.sin(yaw), np.cos(yaw)], axis=-1)


def _line_echoes(path: TracePath, lines: Lines, alpha: float, floor: float):
    if lines.depth_m.size == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
    mid = 0.5 * (lines.a_m + lines.b_m)
    reach = 0.5 * float(np.max(np.linalg.norm(lines.b_m - lines.a_m, axis=1))) + R_SEARCH_M
    pairs = cKDTree(path.xy_m).sparse_distance_matrix(cKDTree(mid), reach, output_type="ndarray")
    k, j = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    ab = lines.b_m[j] - lines.a_m[j]
    length2 = np.maximum(np.sum(ab**2, axis=1), 1e-12)
    u = np.clip(np.sum((path.xy_m[k] - lines.a_m[j]) * ab, axis=1) / length2, 0.0, 1.0)
    r = np.linalg.norm(path.xy_m[k] - (lines.a_m[j] + u[:, None] * ab), axis=1)
    along = ab / np.sqrt(length2)[:, None]
    pol = POL_FLOOR + (1 - POL_FLOOR) * np.sum(along * _antenna_axis(path.yaw_rad[k]), axis=1) ** 2
    dt, a = _echo(r, lines.depth_m[j], lines.amp[j] * pol, path.wave_speed_mpns[k], alpha)
    keep = (r < R_SEARCH_M) & (np.abs(a) > floor)
    return k[keep], path.t_tx_ns[k[keep]] + dt[keep], a[keep]


def _rebar_echoes(path: TracePath, subsurface: Subsurface, alpha: float, floor: float):
    ks, taus, amps = [], [], []
    tiles = np.floor(path.xy_m / TILE_M).astype(np.int64)
    for ti in np.unique(tiles, axis=0):
        mat = subsurface.tile(int(ti[0]), int(ti[1])).rebar
        if mat is None:
            continue
        k = np.flatnonzero(np.all(tiles == ti, axis=1))
        rel = path.xy_m[k] - (ti * TILE_M + np.asarray(mat.offset_m))
        c, s = np.cos(mat.angle_rad), np.sin(mat.angle_rad)
        local = np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=1)
        axis = _antenna_axis(path.yaw_rad[k])
        m_max = int(np.ceil(R_SEARCH_M / mat.spacing_m)) + 1
        for fam, bar_dir in ((1, (c, s)), (0, (-s, c))):
            # family 1: bars along the mat's x axis, spaced in local y; family 0: the other way.
            q = local[:, fam]
            k0 = np.round(q / mat.spacing_m)
            r = np.abs(q[:, None] - (k0[:, None] + np.arange(-m_max, m_max + 1)) * mat.spacing_m).ravel()
            kk = np.repeat(k, 2 * m_max + 1)
            pol = POL_FLOOR + (1 - POL_FLOOR) * (axis @ np.asarray(bar_dir)) ** 2
            pol = np.repeat(pol, 2 * m_max + 1)
            for depth, amp in ((mat.cover_m, mat.amp), (mat.bottom_m, mat.amp * mat.bottom_ratio)):
                dt, a = _echo(r, np.full_like(r, depth), -amp * pol, path.wave_speed_mpns[kk], alpha)
                keep = (r < R_SEARCH_M) & (np.abs(a) > floor)
                ks.append(kk[keep])
                taus.append(path.t_tx_ns[kk[keep]] + dt[keep])
                amps.append(a[keep])
    if not ks:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
    return np.concatenate(ks), np.concatenate(taus), np.concatenate(amps)


def reflection_traces(path: TracePath, subsurface: Subsurface) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free echoes: reflectors (points, lines, rebar) and interfaces, each (K, 201) counts."""
    m = subsurface.model
    alpha = m.attenuation_npm
    floor = 0.01
    n = path.xy_m.shape[0]
    refl = np.zeros((n, SAMPLES_PER_TRACE))
    iface = np.zeros((n, SAMPLES_PER_TRACE))
    for b0 in range(0, n, _BLOCK):
        sl = slice(b0, min(n, b0 + _BLOCK))
        blk = TracePath(path.xy_m[sl], path.yaw_rad[sl], path.wave_speed_mpns[sl], path.t_tx_ns[sl])
        nb = blk.xy_m.shape[0]
        # Anything within reach lies in a tile overlapping the block's box grown by the reach.
        tiles = subsurface.tiles_in(blk.xy_m.min(axis=0) - R_SEARCH_M, blk.xy_m.max(axis=0) + R_SEARCH_M)
        parts = [
            _point_echoes(blk, Points.concat([t.points for t in tiles]), alpha, floor),
            _line_echoes(blk, Lines.concat([t.lines for t in tiles]), alpha, floor),
            _rebar_echoes(blk, subsurface, alpha, floor),
        ]
        k = np.concatenate([p[0] for p in parts])
        tau = np.concatenate([p[1] for p in parts])
        refl[sl] = _accumulate(k, tau, np.concatenate([p[2] for p in parts]), nb)

        depth, coef = subsurface.interfaces_at(blk.xy_m[:, 0], blk.xy_m[:, 1])  # (nb, I)
        kk = np.repeat(np.arange(nb), depth.shape[1])
        d = depth.ravel()
        R = np.sqrt(d**2 + (0.5 * ANTENNA_SEP_M) ** 2)
        a = A_REF_COUNTS * np.tile(coef, nb) * np.exp(-2.0 * alpha * d) * (R_REF_M / (2.0 * d))
        iface[sl] = _accumulate(kk, blk.t_tx_ns[kk] + 2.0 * R / blk.wave_speed_mpns[kk], a, nb)
    return refl, iface


@dataclass(frozen=True, eq=False)
class Traces:
    """Synthesised traces: ``counts`` (K, 201) int16 and per trace the noise-free echo energies
    (counts^2) of the reflectors (``reflector_energy``) and of the interfaces."""

    counts: np.ndarray
    reflector_energy: np.ndarray
    interface_energy: np.ndarray


def time_zero_ns(rng: np.random.Generator, t_s: np.ndarray) -> np.ndarray:
    """Transmit time within each trace (K,) ns: a slow thermal drift plus picosecond jitter."""
    return T_TX_NS + ou_process(rng, t_s, tau_s=60.0, sigma=0.02) + rng.normal(0.0, 0.002, t_s.size)


def synthesize(path: TracePath, subsurface: Subsurface, rng: np.random.Generator, t_s: np.ndarray) -> Traces:
    """Raw int16 traces along ``path`` taken at times ``t_s`` (K,) seconds; noise drawn from ``rng``."""
    refl, iface = reflection_traces(path, subsurface)
    n = path.xy_m.shape[0]
    t = T_NS[None, :]
    t_air = (path.t_tx_ns + ANTENNA_SEP_M / C_AIR_MPNS)[:, None]
    t_gnd = (path.t_tx_ns + ANTENNA_SEP_M / path.wave_speed_mpns)[:, None]
    direct = A_AIR_COUNTS * ricker(t - t_air) + A_GROUND_COUNTS * ricker(t - t_gnd)

    since = t - t_air
    onset = np.clip(since / 1.0, 0.0, 1.0) ** 2
    ring_scale = rng.uniform(0.8, 1.2)
    ringing = np.zeros((n, T_NS.size))
    for amp, f, decay, phase in RINGING:
        ringing += amp * np.exp(-np.maximum(since, 0.0) / decay) * np.sin(2 * np.pi * f * since + phase)
    ringing *= ring_scale * onset

    dc = rng.uniform(-300.0, 300.0) + ou_process(rng, t_s, tau_s=20.0, sigma=80.0)
    wow = rng.uniform(-800.0, 800.0) + ou_process(rng, t_s, tau_s=10.0, sigma=200.0)
    drift = dc[:, None] + wow[:, None] * (1.0 - np.exp(-t / 6.0))

    noise = rng.normal(0.0, subsurface.model.noise_counts, (n, T_NS.size))
    raw = direct + ringing + drift + refl + iface + noise
    counts = np.clip(np.rint(raw), -32768, 32767).astype(np.int16)
    return Traces(counts, np.sum(refl**2, axis=1), np.sum(iface**2, axis=1))
