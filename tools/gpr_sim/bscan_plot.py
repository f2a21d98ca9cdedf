"""Whole-track B-scan pictures of a CMU-GPR sequence (matplotlib, Agg backend).

The traces go through `site_stats.quick_process` with the site's SEC gain (the CMU-GPR
utilities' presets); the colour scale is clipped at a high percentile so a few strong
echoes do not wash out the rest. The bottom axis counts traces, the top axis shows metres
travelled, the left axis two-way time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bag_convert import schema
from bag_convert.tables import CmuGprSequence
from gpr_sim.site_stats import DEFAULT_SEC, SEC_PRESETS, quick_process, sec_gain, travelled_distance_m


def processed_bscan(seq: CmuGprSequence) -> np.ndarray:
    """The displayed image: processed traces (N, 201) with the site's SEC gain."""
    counts = seq.gpr.counts
    a, b, thr = SEC_PRESETS.get(seq.site, DEFAULT_SEC)
    return quick_process(counts, gain=sec_gain(counts.shape[1], a, b, thr))


def _richest_excerpt(img: np.ndarray, n_traces: int) -> int:
    """Start index of the ``n_traces`` run of columns (of img (S, N)) with the most energy."""
    if img.shape[1] <= n_traces:
        return 0
    energy = np.concatenate([[0.0], np.cumsum(np.sum(img**2, axis=0))])
    return int(np.argmax(energy[n_traces:] - energy[:-n_traces]))


def _panel(ax, img, first: int, dist: np.ndarray, lim: float, dt_ns: float) -> None:
    n = img.shape[1]
    ax.imshow(
        img,
        aspect="auto",
        cmap="gray",
        vmin=-lim,
        vmax=lim,
        extent=(first - 0.5, first + n - 0.5, img.shape[0] * dt_ns, 0.0),
        interpolation="antialiased",
    )
    ax.set_xlabel("trace index")
    ax.set_ylabel("two-way time (ns)")
    idx = np.arange(first, first + n, dtype=np.float64)
    # Strictly increasing (standing still repeats a distance) so the axis can be inverted.
    d_inc = dist + (idx - first) * 1e-9

    def to_m(i: np.ndarray) -> np.ndarray:
        return np.interp(i, idx, d_inc)

    def to_idx(m: np.ndarray) -> np.ndarray:
        return np.interp(m, d_inc, idx)

    top = ax.secondary_xaxis("top", functions=(to_m, to_idx))
    top.set_xlabel("metres travelled")


def plot_bscan(
    seq: CmuGprSequence,
    png_path: str | Path,
    *,
    distance_source: str = "auto",
    clip_percentile: float = 99.0,
    excerpt_traces: int = 400,
    width_in: float = 16.0,
    height_in: float = 8.0,
    dpi: int = 120,
) -> Path:
    """Render the whole track's B-scan, and below it the richest ``excerpt_traces`` traces at
    full resolution (0 for none), to ``png_path``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img = processed_bscan(seq).T  # (201, N): time down, traces across
    dist, used = travelled_distance_m(seq, seq.gpr.t_ns, source=distance_source)
    dist = dist - dist[0] if dist.size else dist
    n = img.shape[1]
    dt_ns = schema.SAMPLE_INTERVAL_PS / 1000.0
    lim = float(np.percentile(np.abs(img), clip_percentile)) or 1.0
    show_excerpt = 0 < excerpt_traces < n
    rows = 2 if show_excerpt else 1
    fig, axes = plt.subplots(rows, 1, figsize=(width_in, height_in if rows == 2 else height_in / 2), dpi=dpi,
                             layout="constrained", squeeze=False)
    length = float(dist[-1]) if n else 0.0
    fig.suptitle(f"{seq.site}  ·  {seq.name}  ·  {n} traces, {length:.1f} m travelled ({used} distance)")
    _panel(axes[0, 0], img, 0, dist, lim, dt_ns)
    axes[0, 0].set_title("whole track", fontsize="small")
    if show_excerpt:
        first = _richest_excerpt(img, excerpt_traces)
        part = slice(first, first + excerpt_traces)
        _panel(axes[1, 0], img[:, part], first, dist[part], lim, dt_ns)
        label = f"traces {first}-{first + excerpt_traces - 1} (the stretch with the most echo energy)"
        axes[1, 0].set_title(label, fontsize="small")
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png_path)
    plt.close(fig)
    return png_path
