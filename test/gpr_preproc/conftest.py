"""Small synthetic GPR sequences for the gpr_preproc tests (generated, never stored)."""

from __future__ import annotations

import numpy as np
import pytest

FS_HZ = 5e9
N_SAMPLES = 201


def ricker(t_s: np.ndarray, f_hz: float = 500e6) -> np.ndarray:
    """Ricker wavelet of peak frequency `f_hz` at times `t_s` (peak 1 at t = 0)."""
    a = (np.pi * f_hz * t_s) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


def synthetic_sequence(
    n_traces: int,
    *,
    seed: int = 0,
    gaps: tuple[int, ...] = (),
    gap_s: float = 1.0,
    rate_hz: float = 20.0,
    speed_mps: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns (N,) int64, counts (N, 201) int16)``: airwave, diffraction hyperbolas, a flat
    interface, a cubic wow drift, white noise and stamp jitter; a gap of `gap_s` before each
    trace index in `gaps`."""
    rng = np.random.default_rng(seed)
    dt_ns = np.full(n_traces, 1e9 / rate_hz) + rng.normal(0.0, 1e6, n_traces)
    for g in gaps:
        dt_ns[g] += gap_s * 1e9
    t_ns = (1_700_000_000 * 10**9 + np.cumsum(dt_ns)).astype(np.int64)
    x_m = speed_mps * (t_ns - t_ns[0]) * 1e-9
    t_s = np.arange(N_SAMPLES) / FS_HZ
    v_mpns = 0.1
    airwave_s = 6e-9
    traces = 3000.0 * ricker(t_s[None, :] - airwave_s)
    traces = np.repeat(traces, n_traces, axis=0)
    traces += 400.0 * ricker(t_s[None, :] - airwave_s - 2 * 0.6 / v_mpns * 1e-9)  # flat interface 0.6 m
    for _ in range(6):
        x0, depth = rng.uniform(x_m[0], x_m[-1] + 0.1), rng.uniform(0.2, 1.4)
        two_way_s = 2.0 * np.sqrt(depth**2 + (x_m - x0) ** 2) / v_mpns * 1e-9
        amp = rng.uniform(300.0, 1200.0) * np.exp(-((x_m - x0) ** 2) / 0.5)
        traces += amp[:, None] * ricker(t_s[None, :] - airwave_s - two_way_s[:, None])
    u = np.linspace(-1.0, 1.0, N_SAMPLES)
    wow = rng.uniform(-300, 300, (n_traces, 4)) @ np.vstack([u**3, u**2, u, np.ones_like(u)])
    traces += wow + rng.normal(0.0, 40.0, traces.shape)
    return t_ns, np.clip(np.round(traces), -32768, 32767).astype(np.int16)


@pytest.fixture
def make_sequence():
    """The `synthetic_sequence` factory."""
    return synthetic_sequence
