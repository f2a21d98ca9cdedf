"""Forward speed from a wheel encoder's cumulative distance, with its variance.

The CMU-GPR encoder logs the signed distance travelled, quantised to whole ticks. The speed at
sample i is the central difference over a span of about `span_s`:

    v_i = (d[i+h] - d[i-h]) / (t[i+h] - t[i-h]),   h = max(1, round(span_s / (2 * median dt)))

(one-sided at the ends). Its variance adds the quantisation of the two distances (each uniform
over one tick q: q²/12, so 2 * q²/12 over Δt²) and a white speed noise `sigma_mps²` for what
quantisation does not cover (slip, uneven floor). The tick q is the smallest distance step the
log shows (the smallest non-zero step), which works on real logs where the
encoder's resolution is not written down.
"""

from __future__ import annotations

import numpy as np


def tick_size_m(dist_m: np.ndarray) -> float:
    """The encoder resolution seen in a cumulative distance log (N,); 0 when it never moved."""
    steps = np.abs(np.diff(np.asarray(dist_m, dtype=np.float64)))
    steps = steps[steps > 1e-9]
    return float(np.min(steps)) if steps.size else 0.0


def forward_speed(
    t_ns: np.ndarray, dist_m: np.ndarray, *, span_s: float = 0.1, sigma_mps: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """Speed (N,) in m/s and its variance (N,) in m²/s² at every sample of the log."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    dist_m = np.asarray(dist_m, dtype=np.float64)
    n = t_ns.size
    if n < 2:
        return np.zeros(n), np.full(n, sigma_mps**2)
    dt_med_s = float(np.median(np.diff(t_ns))) * 1e-9
    h = max(1, int(round(span_s / (2.0 * dt_med_s)))) if dt_med_s > 0 else 1
    idx = np.arange(n)
    hi = np.minimum(idx + h, n - 1)
    lo = np.maximum(idx - h, 0)
    dt_s = (t_ns[hi] - t_ns[lo]) * 1e-9
    v_mps = (dist_m[hi] - dist_m[lo]) / dt_s
    q = tick_size_m(dist_m)
    var = (2.0 * q**2 / 12.0) / dt_s**2 + sigma_mps**2
    return v_mps, var
