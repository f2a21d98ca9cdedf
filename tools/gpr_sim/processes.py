"""Small random processes shared by the sensor and radar models."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter


def ou_process(rng: np.random.Generator, t_s: np.ndarray, *, tau_s: float, sigma: float) -> np.ndarray:
    """A stationary Ornstein-Uhlenbeck process sampled at times ``t_s`` (N,) s, std ``sigma``.

    The samples are taken as evenly spaced at the mean step (stamps here are near-uniform),
    which makes it one first-order recursive filter over white noise.
    """
    n = int(np.size(t_s))
    if n == 0:
        return np.zeros(0)
    z = rng.standard_normal(n)
    step = float(np.mean(np.diff(t_s))) if n > 1 else 1.0
    decay = float(np.exp(-step / tau_s))
    drive = z * sigma * np.sqrt(1.0 - decay**2)
    drive[0] = sigma * z[0]
    return lfilter([1.0], [1.0, -decay], drive)


def random_walk(
    rng: np.random.Generator, t_s: np.ndarray, *, start: np.ndarray, density: float
) -> np.ndarray:
    """A Wiener process per column: ``start`` (D,) plus increments ``density * sqrt(dt)``, (N, D)."""
    n = int(np.size(t_s))
    start = np.atleast_1d(np.asarray(start, dtype=np.float64))
    dt = np.diff(t_s, prepend=t_s[:1]) if n else np.zeros(0)
    steps = rng.standard_normal((n, start.size)) * (density * np.sqrt(dt))[:, None]
    return start + np.cumsum(steps, axis=0)


def episodes(
    rng: np.random.Generator, duration_s: float, *, per_min: float, length_s: tuple[float, float]
) -> np.ndarray:
    """Poisson episodes over [0, duration_s): (E, 2) start and end seconds, sorted, non-overlapping."""
    n = int(rng.poisson(per_min * duration_s / 60.0))
    start = np.sort(rng.uniform(0.0, duration_s, n))
    length = rng.uniform(*length_s, n)
    spans = np.zeros((n, 2))
    last_end = -np.inf
    for i in range(n):
        s = max(start[i], last_end)
        spans[i] = (s, s + length[i])
        last_end = s + length[i]
    return spans


def in_episodes(t_s: np.ndarray, spans: np.ndarray) -> np.ndarray:
    """(N,) bool: which times fall inside any of the spans (E, 2)."""
    inside = np.zeros(np.shape(t_s), dtype=bool)
    for a, b in spans:
        inside |= (t_s >= a) & (t_s < b)
    return inside
