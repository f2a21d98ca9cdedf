"""What a site's radar data looks like, measured from the four CSV files alone.

Nothing here reads the truth sidecar: the same statistics run on real CMU-GPR folders.

- `quick_process`: a minimal filter chain (per-trace dewow, moving background removal,
  optional SEC gain) kept in one function so the project's full chain (gpr_preproc) can
  replace it later.
- `travelled_distance_m`: metres travelled at each trace, from the total station (thinned
  to 5 cm steps so its mm noise does not add up while standing) or the wheel encoder.
- `sequence_stats`: the fraction of feature-sparse 1 m windows (hardly any sample stands
  out of the noise) and the along-track autocorrelation with its strongest period.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from bag_convert.tables import CmuGprSequence
from gpr_sim.errors import SimError

SEC_PRESETS = {"gates_g": (0.03, 0.7, 80), "nsh_b": (0.06, 0.5, 80), "nsh_h": (0.015, 0.0, 100)}
"""SEC gain (a, b, threshold sample) per site, as in the CMU-GPR utilities."""
DEFAULT_SEC = (0.03, 0.5, 80)
ECHO_SIGMAS = 4.0
"""A sample is part of an echo when it exceeds this many noise standard deviations."""
SPARSE_ECHO_FRACTION = 0.01
"""A window is feature-sparse when fewer than this fraction of its samples are echo samples."""
DIRECT_WAVE_GUARD = 10
"""Samples after the strongest sample of the mean trace that belong to the direct wave."""


def sec_gain(n_samples: int, a: float, b: float, threshold: int) -> np.ndarray:
    """SEC gain g(n) = n^b exp(a n) per sample index, held flat after ``threshold``: (n_samples,)."""
    n = np.minimum(np.arange(n_samples, dtype=np.float64), threshold) + 1.0
    g = n**b * np.exp(a * n)
    return g / g[0]


def quick_process(
    counts: np.ndarray,
    *,
    dewow_samples: int = 21,
    background_traces: int = 101,
    gain: np.ndarray | None = None,
) -> np.ndarray:
    """Raw traces (N, S) → dewowed, background-removed (and gained) traces (N, S) float64.

    Dewow subtracts each trace's running mean over ``dewow_samples``; background removal
    subtracts the running mean trace over ``background_traces`` neighbours, which removes
    the direct wave, the ringing and flat interfaces but keeps anything that changes along
    the track. ``gain`` (S,) multiplies every trace.
    """
    x = np.asarray(counts, dtype=np.float64)
    x = x - uniform_filter1d(x, dewow_samples, axis=1, mode="nearest")
    x = x - uniform_filter1d(x, min(background_traces, x.shape[0]), axis=0, mode="nearest")
    if gain is not None:
        x = x * gain
    return x


def direct_wave_end(counts: np.ndarray) -> int:
    """First sample index below the direct wave: the mean trace's peak plus a guard."""
    mean = np.mean(np.asarray(counts, dtype=np.float64), axis=0)
    return int(np.argmax(np.abs(mean - np.median(mean)))) + DIRECT_WAVE_GUARD


def noise_sigma(x: np.ndarray, *, sample_interval_ns: float = 0.2, cutoff_ghz: float = 1.8) -> float:
    """White-noise std of traces (N, S), from their spectrum above ``cutoff_ghz``.

    A 500 MHz GPR puts almost no energy above 1.8 GHz (a 500 MHz Ricker is 80 dB down
    there), so that band is noise. Each trace is Hann-tapered so the strong echoes near its
    ends do not leak into the band; for white noise every bin then has the power
    sigma^2 * sum(w^2). The median over traces is returned.
    """
    x = np.asarray(x, dtype=np.float64)
    w = np.hanning(x.shape[1] + 2)[1:-1]
    spec = np.fft.rfft((x - x.mean(axis=1, keepdims=True)) * w, axis=1)
    f = np.fft.rfftfreq(x.shape[1], d=sample_interval_ns)
    band = (f >= cutoff_ghz) & (f < f[-1] - 1e-9)
    power = np.mean(np.abs(spec[:, band]) ** 2, axis=1)
    return float(np.sqrt(np.median(power) / np.sum(w**2)))


def travelled_distance_m(
    seq: CmuGprSequence, t_ns: np.ndarray, *, source: str = "auto"
) -> tuple[np.ndarray, str]:
    """Metres travelled (non-decreasing) at stamps ``t_ns`` (N,), and the source used.

    ``source`` is ``ts`` (total station), ``wheel`` or ``auto`` (the total station when it
    covers at least 80 % of the stamps' time span, else the wheel).
    """
    t = np.asarray(t_ns, dtype=np.int64)
    ts = seq.total_station
    if source == "auto":
        span = max(int(t[-1] - t[0]), 1) if t.size else 1
        cover = (int(ts.t_ns[-1] - ts.t_ns[0]) / span) if len(ts) >= 10 else 0.0
        source = "ts" if cover >= 0.8 else "wheel"
    if source == "ts":
        if len(ts) < 2:
            raise SimError(f"{seq.name}: the total station has {len(ts)} samples; use the wheel distance")
        tk, s = _ts_distance_knots(ts.t_ns, ts.pos_m)
    elif source == "wheel":
        d = seq.wheel.dist_m
        s = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(d)))])
        tk = seq.wheel.t_ns
    else:
        raise SimError(f"distance source {source!r} is not one of auto, ts, wheel")
    base = t[0] if t.size else 0
    return np.interp((t - base) / 1e9, (tk - base) / 1e9, s), source


TS_STEP_M = 0.05
"""The total-station track is thinned to steps of at least this, far above its mm noise."""
TS_STANDING_M = 0.015
"""Less than this since the last kept point means the cart was standing, not creeping."""


def _ts_distance_knots(t_ns: np.ndarray, pos_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K,) stamps and (K,) cumulative distance of the thinned total-station track.

    A point is kept when it is TS_STEP_M from the last kept one; if the cart stood in
    between (the sample before lies within TS_STANDING_M of the last kept point), that
    sample is kept too, with the old distance, so standing still stays flat.
    """
    knots_t, knots_s = [int(t_ns[0])], [0.0]
    last_i, dist = 0, 0.0
    for i in range(1, t_ns.size):
        step = float(np.linalg.norm(pos_m[i] - pos_m[last_i]))
        if step < TS_STEP_M:
            continue
        if i - 1 > last_i and np.linalg.norm(pos_m[i - 1] - pos_m[last_i]) < TS_STANDING_M:
            knots_t.append(int(t_ns[i - 1]))
            knots_s.append(dist)
        dist += step
        knots_t.append(int(t_ns[i]))
        knots_s.append(dist)
        last_i = i
    return np.asarray(knots_t, dtype=np.int64), np.asarray(knots_s)


@dataclass(frozen=True)
class SequenceStats:
    """Statistics of one sequence (see `sequence_stats`)."""

    name: str
    site: str
    n_traces: int
    length_m: float
    distance_source: str
    noise_counts: float
    n_windows: int
    sparse_fraction: float
    median_echo_fraction: float
    acf_period_m: float
    acf_peak: float


def moving_traces(dist_m: np.ndarray, *, min_step_m: float = 0.005) -> np.ndarray:
    """Indices of traces taken after moving at least ``min_step_m`` since the last kept one."""
    keep = [0]
    last = dist_m[0]
    for i in range(1, dist_m.size):
        if dist_m[i] - last >= min_step_m:
            keep.append(i)
            last = dist_m[i]
    return np.asarray(keep)


def window_echo_fraction(
    x: np.ndarray, dist_m: np.ndarray, sigma: float, *, window_m: float = 1.0
) -> np.ndarray:
    """Per window ``window_m`` long (half overlapping): the fraction of samples standing out of the
    noise by more than ``ECHO_SIGMAS`` sigma, (W,). ``x`` (N, S) are processed traces of
    moving traces at distances ``dist_m`` (N,); pure noise gives about 6e-5."""
    out = []
    strong = np.abs(x) > ECHO_SIGMAS * sigma
    start = dist_m[0]
    while start + window_m <= dist_m[-1]:
        sel = (dist_m >= start) & (dist_m < start + window_m)
        if np.count_nonzero(sel) >= 8:
            out.append(float(np.mean(strong[sel])))
        start += 0.5 * window_m
    return np.asarray(out)


def along_track_acf(
    x: np.ndarray, dist_m: np.ndarray, *, dx_m: float = 0.01, max_lag_m: float = 1.5
) -> tuple[np.ndarray, np.ndarray]:
    """Energy-weighted along-track autocorrelation of traces (N, S) resampled every ``dx_m``.

    Returns lags (L,) m and the autocorrelation (L,), 1 at lag 0.
    """
    grid = np.arange(dist_m[0], dist_m[-1], dx_m)
    i1 = np.clip(np.searchsorted(dist_m, grid, side="right"), 1, dist_m.size - 1)
    i0 = i1 - 1
    w = np.clip((grid - dist_m[i0]) / np.maximum(dist_m[i1] - dist_m[i0], 1e-12), 0.0, 1.0)[:, None]
    g = (1.0 - w) * x[i0] + w * x[i1]  # (G, S)
    g = g - g.mean(axis=0)
    n = g.shape[0]
    spec = np.fft.rfft(g, n=2 * n, axis=0)
    acf = np.fft.irfft(np.abs(spec) ** 2, axis=0)[:n].sum(axis=1)
    acf = acf / np.maximum(n - np.arange(n), 1)  # unbiased: each lag averages its own overlap
    n_lag = min(n, int(max_lag_m / dx_m) + 1)
    lags = np.arange(n_lag) * dx_m
    return lags, acf[:n_lag] / acf[0]


MIN_ACF_PEAK = 0.2
"""An autocorrelation peak below this is not a period (noise and random clutter stay under 0.1)."""


def acf_peak(lags_m: np.ndarray, acf: np.ndarray, *, min_lag_m: float = 0.06) -> tuple[float, float]:
    """The along-track period: the first local maximum past ``min_lag_m`` that reaches 80 % of the
    highest one; (period m, autocorrelation there). The period is NaN when the highest maximum
    stays below `MIN_ACF_PEAK` (then the highest maximum is returned), or (NaN, 0) without any."""
    i = np.arange(1, acf.size - 1)
    is_max = (acf[i] > acf[i - 1]) & (acf[i] >= acf[i + 1]) & (lags_m[i] >= min_lag_m)
    peaks = i[is_max]
    if peaks.size == 0:
        return float("nan"), 0.0
    best = acf[peaks].max()
    if best < MIN_ACF_PEAK:
        return float("nan"), float(best)
    first = peaks[np.flatnonzero(acf[peaks] >= 0.8 * best)[0]]
    return float(lags_m[first]), float(acf[first])


def sequence_stats(
    seq: CmuGprSequence,
    *,
    window_m: float = 1.0,
    sparse_below: float = SPARSE_ECHO_FRACTION,
    source: str = "auto",
) -> SequenceStats:
    """Feature sparsity and along-track periodicity of one sequence, from its CSV data only.

    A window is feature-sparse when fewer than ``sparse_below`` of its samples are echo
    samples (see `window_echo_fraction`); the noise is measured in the same processed data.
    """
    counts = seq.gpr.counts
    dist, used = travelled_distance_m(seq, seq.gpr.t_ns, source=source)
    # Standing still repeats one trace; the background is estimated over moving traces only.
    keep = moving_traces(dist)
    xm = quick_process(counts[keep])[:, direct_wave_end(counts) :]
    dm = dist[keep]
    sigma = noise_sigma(xm)
    echo = window_echo_fraction(xm, dm, sigma, window_m=window_m)
    if dm.size >= 16 and dm[-1] - dm[0] > 0.5:
        lags, acf = along_track_acf(xm, dm)
        period, peak = acf_peak(lags, acf)
    else:
        period, peak = float("nan"), 0.0
    return SequenceStats(
        name=seq.name,
        site=seq.site,
        n_traces=len(seq.gpr),
        length_m=float(dist[-1] - dist[0]) if dist.size else 0.0,
        distance_source=used,
        noise_counts=sigma,
        n_windows=int(echo.size),
        sparse_fraction=float(np.mean(echo < sparse_below)) if echo.size else float("nan"),
        median_echo_fraction=float(np.median(echo)) if echo.size else float("nan"),
        acf_period_m=period,
        acf_peak=peak,
    )


def site_summary(stats: Iterable[SequenceStats]) -> dict[str, dict[str, float]]:
    """Per site: sequences, metres, windows, window-weighted sparse fraction, median period."""
    out: dict[str, dict[str, float]] = {}
    by_site: dict[str, list[SequenceStats]] = {}
    for s in stats:
        by_site.setdefault(s.site, []).append(s)
    for site, items in sorted(by_site.items()):
        n_win = sum(s.n_windows for s in items)
        weighted = sum(s.sparse_fraction * s.n_windows for s in items if s.n_windows)
        sparse = weighted / n_win if n_win else np.nan
        periods = [s.acf_period_m for s in items if np.isfinite(s.acf_period_m)]
        out[site] = {
            "sequences": float(len(items)),
            "length_m": float(sum(s.length_m for s in items)),
            "windows": float(n_win),
            "sparse_fraction": float(sparse),
            "acf_period_m": float(np.median(periods)) if periods else float("nan"),
            "acf_peak": float(np.median([s.acf_peak for s in items])),
        }
    return out
