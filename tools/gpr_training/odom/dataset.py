"""Labelled B-scan pairs from CMU-GPR sequence folders, from the four CSVs alone.

The pairs are exactly those `gpr_preproc.bscan.make_pairs` gives (the site's preprocessing
preset unless a config is passed). The label of a pair is the signed distance the
total-station track travels between the two window stamps ``t_prev_ns`` and ``t_curr_ns``:

1. The prism track is smoothed by a Gaussian-weighted local-linear fit (sigma `smooth_s`):
   it is exact for motion at constant velocity, suppresses the mm-level total-station noise
   (which an arc length over raw samples would accumulate, most at stops) and interpolates
   between the few-Hz samples.
2. The smoothed track is evaluated on a grid from ``t_prev`` to ``t_curr`` (step at most
   `arc_step_s`) and the lengths of the grid's chords are summed: the arc length, >= 0.
3. The sign is the sign of the wheel encoder's displacement over the same interval (linear
   interpolation of its cumulative distance); below `still_m` the cart stands and the sign
   is +. The encoder only gives the direction here: its scale error does not enter.

A pair is unlabelled (``valid`` false, label NaN) when the total station does not cover its
interval with margin 2 sigma, or has a gap longer than `max_gap_s` within it (line of sight
lost). ``wheel_m`` is the encoder's own signed displacement over the interval, the baseline
the metrics compare GPR odometry with. The generator's truth sidecar is never read here.

Windows are stored once per sequence (consecutive pairs share one), normalised to unit RMS
(`normalise_window`, the same scaling the network applies on entry) and as float16.

Each sequence also keeps its `TraceStream`: the preprocessed traces before the along-track
Gaussian and the cumulative arc length of the smoothed track, from which training cuts pairs at
any trace offset and any speed factor (`TraceStream.cut`): resampling the trace axis by a factor
``a`` (new trace j at old trace ``s + a j``) shows the same ground passed ``a`` times faster, and
the label is the arc length between the resampled window stamps, exact by construction. The
Gaussian is applied after the resampling, as the chain applies it to real traces at any speed.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpr_training.errors import DatasetError
from gpr_training.odom.config import LabelConfig

FOLDER_SUFFIX = "-cmu-gpr"
_CHUNK = 512


@dataclass(frozen=True, eq=False)
class PairLabels:
    """Labels of N pair intervals: ``dist_m`` (N,) signed track distance (NaN when unlabelled),
    ``wheel_m`` (N,) the encoder's signed displacement (NaN outside its log), ``valid`` (N,) bool."""

    dist_m: np.ndarray
    wheel_m: np.ndarray
    valid: np.ndarray


def smooth_track(t_ns: np.ndarray, pos_m: np.ndarray, query_ns: np.ndarray, *, sigma_s: float) -> np.ndarray:
    """Gaussian-weighted local-linear estimate of the track at the query times.

    Shapes: t_ns (N,) int64 increasing, pos_m (N, D), query_ns (Q,) -> (Q, D). Samples farther
    than 4 sigma are ignored; a query with fewer than two samples near it gets the weighted mean
    (or NaN with none).
    """
    t = np.asarray(t_ns, dtype=np.int64)
    p = np.asarray(pos_m, dtype=np.float64)
    q = np.asarray(query_ns, dtype=np.int64)
    out = np.full((q.size, p.shape[1]), np.nan)
    reach_ns = int(4.0 * sigma_s * 1e9)
    order = np.argsort(q, kind="stable")
    for c0 in range(0, q.size, _CHUNK):
        idx = order[c0 : c0 + _CHUNK]
        lo = int(np.searchsorted(t, q[idx[0]] - reach_ns, side="left"))
        hi = int(np.searchsorted(t, q[idx[-1]] + reach_ns, side="right"))
        if hi <= lo:
            continue
        u = (t[lo:hi][None, :] - q[idx][:, None]) * 1e-9  # (c, n) seconds
        w = np.exp(-0.5 * (u / sigma_s) ** 2) * (np.abs(u) <= 4.0 * sigma_s)
        s0, s1, s2 = w.sum(1), (w * u).sum(1), (w * u * u).sum(1)
        t0, t1 = w @ p[lo:hi], (w * u) @ p[lo:hi]
        det = s0 * s2 - s1 * s1
        linear = det > 1e-12 * np.maximum(s0 * s2, 1e-300)
        with np.errstate(invalid="ignore", divide="ignore"):
            local_linear = (s2[:, None] * t0 - s1[:, None] * t1) / det[:, None]
            est = np.where(linear[:, None], local_linear, t0 / s0[:, None])
        est[s0 <= 1e-12] = np.nan
        out[idx] = est
    return out


def track_distance_m(
    ts_t_ns: np.ndarray, ts_pos_m: np.ndarray, t0_ns: np.ndarray, t1_ns: np.ndarray, cfg: LabelConfig
) -> np.ndarray:
    """Arc length (N,) >= 0 of the smoothed total-station track between t0_ns (N,) and t1_ns (N,)."""
    t0 = np.asarray(t0_ns, dtype=np.int64)
    t1 = np.asarray(t1_ns, dtype=np.int64)
    if t0.size == 0:
        return np.zeros(0)
    steps = np.maximum(1, np.ceil((t1 - t0) * 1e-9 / cfg.arc_step_s).astype(np.int64))
    starts = np.concatenate([[0], np.cumsum(steps + 1)[:-1]])
    frac = np.concatenate([np.arange(n + 1) / n for n in steps])
    owner = np.repeat(np.arange(t0.size), steps + 1)
    grid_ns = t0[owner] + np.rint(frac * (t1 - t0)[owner]).astype(np.int64)
    pts = smooth_track(ts_t_ns, ts_pos_m, grid_ns, sigma_s=cfg.smooth_s)
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    chord = np.append(chord, 0.0)
    chord[starts[1:] - 1] = 0.0  # the chord from one pair's last grid point to the next pair's first
    return np.add.reduceat(chord, starts)


def ts_covers(ts_t_ns: np.ndarray, t0_ns: np.ndarray, t1_ns: np.ndarray, cfg: LabelConfig) -> np.ndarray:
    """(N,) bool: the total station covers [t0 - 2 sigma, t1 + 2 sigma] with no gap > max_gap_s."""
    t = np.asarray(ts_t_ns, dtype=np.int64)
    t0 = np.asarray(t0_ns, dtype=np.int64)
    t1 = np.asarray(t1_ns, dtype=np.int64)
    if t.size < 2:
        return np.zeros(t0.size, dtype=bool)
    margin = int(2.0 * cfg.smooth_s * 1e9)
    lo, hi = t0 - margin, t1 + margin
    big = np.flatnonzero(np.diff(t) > cfg.max_gap_s * 1e9)
    gap_start, gap_end = t[big], t[big + 1]
    overlapping = np.searchsorted(gap_start, hi, side="left") - np.searchsorted(gap_end, lo, side="right")
    return (lo >= t[0]) & (hi <= t[-1]) & (overlapping == 0) & (t1 > t0)


def wheel_displacement_m(
    wheel_t_ns: np.ndarray, wheel_dist_m: np.ndarray, t0_ns: np.ndarray, t1_ns: np.ndarray
) -> np.ndarray:
    """The encoder's signed displacement (N,) from t0_ns to t1_ns (linear interpolation; NaN outside)."""
    t = np.asarray(wheel_t_ns, dtype=np.int64)
    d = np.asarray(wheel_dist_m, dtype=np.float64)
    t0 = np.asarray(t0_ns, dtype=np.int64)
    t1 = np.asarray(t1_ns, dtype=np.int64)
    if t.size < 2:
        return np.full(t0.size, np.nan)
    ref = t[0]
    x = (t - ref).astype(np.float64)
    out = np.interp((t1 - ref).astype(np.float64), x, d) - np.interp((t0 - ref).astype(np.float64), x, d)
    inside = (t0 >= t[0]) & (t1 <= t[-1])
    return np.where(inside, out, np.nan)


def label_intervals(sequence, t0_ns: np.ndarray, t1_ns: np.ndarray, cfg: LabelConfig) -> PairLabels:
    """Labels of the intervals [t0_ns, t1_ns] (N,) of a `bag_convert.tables.CmuGprSequence`."""
    ts, we = sequence.total_station, sequence.wheel
    wheel_m = wheel_displacement_m(we.t_ns, we.dist_m, t0_ns, t1_ns)
    valid = ts_covers(ts.t_ns, t0_ns, t1_ns, cfg) & np.isfinite(wheel_m)
    dist = np.full(valid.size, np.nan)
    if valid.any():
        arc = track_distance_m(ts.t_ns, ts.pos_m, np.asarray(t0_ns)[valid], np.asarray(t1_ns)[valid], cfg)
        sign = np.where(wheel_m[valid] < -cfg.still_m, -1.0, 1.0)
        dist[valid] = sign * arc
    return PairLabels(dist_m=dist, wheel_m=wheel_m, valid=valid)


def white_noise_sigma(d2: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Robust sigma of the white noise under second differences ``d2`` along the track (over ``axis``; all
    values when None): the MAD of ``x[i+1] - 2 x[i] + x[i-1]``, whose white-noise variance is 6 sigma^2."""
    return 1.4826 * np.median(np.abs(d2), axis=axis) / np.sqrt(6.0)


def normalise_window(x: np.ndarray) -> np.ndarray:
    """Windows ``(..., R, W)`` scaled to unit RMS each (an all-zero window stays zero), float32."""
    a = np.asarray(x, dtype=np.float32)
    rms = np.sqrt(np.mean(np.square(a, dtype=np.float64), axis=(-2, -1), keepdims=True) + 1e-12)
    return (a / rms).astype(np.float32)


@dataclass(frozen=True, eq=False)
class TraceStream:
    """The preprocessed trace stream of one sequence, before the along-track Gaussian.

    ``traces`` (T, R) float16, all gap-free segments one after the other, scaled by one factor to
    unit RMS; ``t_ns`` (T,) int64 their stamps; ``segments`` (G, 2) int64 ``[start, stop)`` trace
    ranges of the segments; ``gauss`` (2r+1,) float32 along-track weights (``(1,)`` = none);
    ``arc_t_ns`` (A,) int64 and ``arc_m`` (A,) the cumulative arc length of the smoothed
    total-station track on a grid; ``ts_t_ns`` the total-station stamps (coverage test).
    """

    traces: np.ndarray
    t_ns: np.ndarray
    segments: np.ndarray
    gauss: np.ndarray
    arc_t_ns: np.ndarray
    arc_m: np.ndarray
    ts_t_ns: np.ndarray
    label_cfg: LabelConfig
    noise_rms: float = 0.0
    """Robust estimate of the per-trace white noise in ``traces`` (from second differences along the track)."""
    window_wavelet: tuple[str, int] | None = None
    """(wavelet, level) of the preprocessing's per-window 2-D denoising (``wavelet_mode: window``), applied to
    every window cut; None when the preprocessing denoises per trace."""

    @property
    def radius(self) -> int:
        """Traces the along-track Gaussian reaches on each side."""
        return (self.gauss.size - 1) // 2

    def distance_m(self, t0_ns: np.ndarray, t1_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unsigned track distance (N,) between t0_ns (N,) and t1_ns (N,) and whether it is labelled (N,)."""
        ref = self.arc_t_ns[0]
        grid = (self.arc_t_ns - ref).astype(np.float64)
        s0 = np.interp((np.asarray(t0_ns) - ref).astype(np.float64), grid, self.arc_m)
        s1 = np.interp((np.asarray(t1_ns) - ref).astype(np.float64), grid, self.arc_m)
        valid = ts_covers(self.ts_t_ns, np.asarray(t0_ns), np.asarray(t1_ns), self.label_cfg)
        return np.abs(s1 - s0), valid

    def cut(
        self, segment: np.ndarray, start: np.ndarray, factor: np.ndarray, *, window_traces: int, step_traces: int,
        rng: np.random.Generator | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """N pairs resampled from the stream: pair i's new trace j lies at old trace
        ``start[i] + factor[i] * j`` (linear interpolation, clamped to its segment, which is what
        the chain's edge replication does), j from 0 to ``step_traces + window_traces - 1``; the
        Gaussian is applied after resampling.

        segment (N,) int, start (N,) float, factor (N,) float -> prev (N, R, W) float32 and curr
        (N, R, W) float32 (not normalised), t_prev_ns (N,) and t_curr_ns (N,) int64 window stamps
        (centre of each window, as `gpr_preproc.bscan.window_stamp_ns` for even W).

        Interpolating between two traces averages their noise (variance down by ``2 f (1 - f)`` at
        fraction f), which a network could read the factor from; with ``rng`` each interpolated
        trace gets that much fresh white noise of `noise_rms` back.
        """
        w, k, r = window_traces, step_traces, self.radius
        seg = self.segments[np.asarray(segment, dtype=np.int64)]
        s = np.asarray(start, dtype=np.float64)[:, None]
        a = np.asarray(factor, dtype=np.float64)[:, None]
        pos = s + a * np.arange(-r, k + w + r, dtype=np.float64)[None, :]  # (N, L)
        pos = np.clip(pos, seg[:, :1], seg[:, 1:] - 1)
        i0 = np.minimum(np.floor(pos).astype(np.int64), seg[:, 1:] - 2).clip(min=seg[:, :1])
        frac = (pos - i0).astype(np.float32)[:, :, None]
        lo, hi = self.traces[i0].astype(np.float32), self.traces[np.minimum(i0 + 1, seg[:, 1:] - 1)]
        block = lo + frac * (hi.astype(np.float32) - lo)  # (N, L, R)
        if rng is not None and self.noise_rms > 0:
            top_up = self.noise_rms * np.sqrt(2.0 * frac * (1.0 - frac))
            block += top_up * rng.standard_normal(block.shape, dtype=np.float32)
        if r:
            block = sum(float(g) * block[:, j : j + k + w] for j, g in enumerate(self.gauss))
        block = np.ascontiguousarray(block.transpose(0, 2, 1))  # (N, R, k + w)
        prev, curr = block[:, :, :w], block[:, :, k:]
        if self.window_wavelet is not None:
            from gpr_preproc.filters import bayes_shrink_2d

            name, level = self.window_wavelet
            prev, curr = (np.stack([bayes_shrink_2d(x, wavelet=name, level=level) for x in side]).astype(np.float32)
                          for side in (prev, curr))
        idx = np.arange(self.t_ns.size, dtype=np.float64)
        ref = self.t_ns[0]
        rel = (self.t_ns - ref).astype(np.float64)
        centre = (w - 1) / 2.0
        t_prev = ref + np.rint(np.interp(s[:, 0] + a[:, 0] * centre, idx, rel)).astype(np.int64)
        t_curr = ref + np.rint(np.interp(s[:, 0] + a[:, 0] * (k + centre), idx, rel)).astype(np.int64)
        return prev, curr, t_prev, t_curr


def cumulative_arc_m(ts_t_ns: np.ndarray, ts_pos_m: np.ndarray, cfg: LabelConfig) -> tuple[np.ndarray, np.ndarray]:
    """The smoothed total-station track's cumulative arc length on a grid of step `arc_step_s` over
    the track's span: grid stamps (A,) int64 and lengths (A,) m (chords across gaps count 0)."""
    t = np.asarray(ts_t_ns, dtype=np.int64)
    if t.size < 2:
        return np.array([0, 1], dtype=np.int64), np.zeros(2)
    step_ns = int(cfg.arc_step_s * 1e9)
    grid = np.arange(int(t[0]), int(t[-1]) + step_ns, step_ns, dtype=np.int64)
    pts = smooth_track(t, ts_pos_m, grid, sigma_s=cfg.smooth_s)
    chord = np.nan_to_num(np.linalg.norm(np.diff(pts, axis=0), axis=1), nan=0.0)
    return grid, np.concatenate([[0.0], np.cumsum(chord)])


@dataclass(frozen=True, eq=False)
class SequencePairs:
    """The labelled pairs of one sequence.

    ``windows`` (M, R, W) float16 unit-RMS windows; pair i is ``(windows[prev_idx[i]],
    windows[curr_idx[i]])``. Per pair (N,): ``prev_idx``, ``curr_idx``, ``pair_index``,
    ``t_prev_ns``, ``t_curr_ns`` (int64) and ``labels``.
    """

    name: str
    site: str
    windows: np.ndarray
    prev_idx: np.ndarray
    curr_idx: np.ndarray
    pair_index: np.ndarray
    t_prev_ns: np.ndarray
    t_curr_ns: np.ndarray
    labels: PairLabels
    stream: TraceStream | None = None

    def __len__(self) -> int:
        return int(self.pair_index.size)

    def pair(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The two windows of pair i, (R, W) float32 each."""
        prev = self.windows[self.prev_idx[i]].astype(np.float32)
        return prev, self.windows[self.curr_idx[i]].astype(np.float32)

    def recut(
        self, factor: float, *, window_traces: int, step_traces: int, rng: np.random.Generator | None = None,
        index: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pairs ``index`` (M,) (default all N) cut again from the `stream` (`TraceStream.cut`), centred on
        the same place, their traces resampled by ``factor``: the same ground seen ``factor`` times faster.
        Factor 1 gives the pairs themselves (to float16 rounding); ``rng`` tops up the noise interpolation
        removes.

        Returns prev, curr (M, R, W) float32 unit RMS, the unsigned track distance (M,) [m] between the
        new window stamps, and whether that distance is labelled and the new span stays inside the
        pair's gap-free segment (M,) bool. DatasetError without a stream.
        """
        st = self.stream
        if st is None:
            raise DatasetError(f"{self.name}: no trace stream to cut the pairs again from")
        t_prev_ns = self.t_prev_ns if index is None else self.t_prev_ns[np.asarray(index, dtype=np.int64)]
        w, k = window_traces, step_traces
        first = np.searchsorted(st.t_ns, t_prev_ns) - w // 2  # the prev window's first trace
        seg = np.searchsorted(st.segments[:, 0], first, side="right") - 1
        span = k + w - 1
        start = first + span / 2.0 - factor * span / 2.0
        prev, curr, t_prev, t_curr = st.cut(
            seg, start, np.full(t_prev_ns.size, factor), window_traces=w, step_traces=k, rng=rng
        )
        dist, labelled = st.distance_m(t_prev, t_curr)
        inside = (start >= st.segments[seg, 0]) & (start + factor * span <= st.segments[seg, 1] - 1)
        return normalise_window(prev), normalise_window(curr), dist, labelled & inside


def _processed_segments(sequence, cfg) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The chain of `gpr_preproc.bscan.make_pairs` up to, not including, the along-track Gaussian
    (which commutes with the per-trace depth resampling): kept stamps (N,), ``[(start, stop)]`` of
    the gap-free segments and their traces, each ``(n, R)`` float64."""
    from gpr_preproc import chain, filters
    from gpr_preproc.traces import check_sequence, segment_bounds

    t, x, _ = check_sequence(sequence.gpr.t_ns, sequence.gpr.counts, cfg, drop_bad=True)
    bounds = np.array(segment_bounds(t, cfg), dtype=np.int64).reshape(-1, 2)
    bg = chain.background_weights(cfg)
    out = []
    for start, stop in bounds:
        y = chain.front_chain(x[start:stop], cfg)
        if bg is not None:
            y = y - filters.along_track(y, bg)
        out.append(chain.depth_chain(chain.back_chain(y, cfg), cfg))
    return t, bounds, out


def pairs_from_sequence(sequence, *, preproc=None, labels: LabelConfig | None = None) -> SequencePairs:
    """Preprocess a `CmuGprSequence`, cut its pairs and label them, and keep its `TraceStream`.

    ``preproc`` is a `gpr_preproc.config.PreprocConfig`; by default the preset of the sequence's site.
    The pairs are those of `gpr_preproc.bscan.make_pairs` (with ``drop_bad``).
    """
    from gpr_preproc import chain, filters
    from gpr_preproc.bscan import segment_pairs
    from gpr_preproc.config import PreprocConfig

    cfg = preproc if preproc is not None else PreprocConfig.for_site(sequence.site)
    label_cfg = labels if labels is not None else LabelConfig()
    t, bounds, segments = _processed_segments(sequence, cfg)
    gauss = chain.gauss_weights(cfg)
    pairs = []
    for segment, ((start, stop), pre) in enumerate(zip(bounds, segments, strict=True)):
        processed = filters.along_track(pre, gauss) if gauss is not None else pre
        pairs += segment_pairs(processed, t[start:stop], segment, len(pairs), cfg)
    if not pairs:
        raise DatasetError(f"{sequence.name}: too short for one B-scan pair ({len(sequence.gpr)} traces)")
    windows: list[np.ndarray] = []
    prev_idx, curr_idx = [], []
    last = None
    for p in pairs:
        shared = last is not None and last.segment == p.segment and last.t_curr_ns == p.t_prev_ns
        if not shared:
            windows.append(p.prev)
        prev_idx.append(len(windows) - 1)
        windows.append(p.curr)
        curr_idx.append(len(windows) - 1)
        last = p
    t_prev = np.array([p.t_prev_ns for p in pairs], dtype=np.int64)
    t_curr = np.array([p.t_curr_ns for p in pairs], dtype=np.int64)
    raw = np.concatenate(segments)
    scale = 1.0 / np.sqrt(np.mean(np.square(raw)) + 1e-12)
    d2 = np.concatenate([np.diff(seg, n=2, axis=0).ravel() for seg in segments if seg.shape[0] > 2] or [np.zeros(1)])
    noise_rms = float(white_noise_sigma(d2) * scale)
    ts = sequence.total_station
    arc_t, arc = cumulative_arc_m(ts.t_ns, ts.pos_m, label_cfg)
    stream = TraceStream(
        traces=(raw * scale).astype(np.float16), t_ns=t, segments=bounds,
        gauss=(gauss if gauss is not None else np.ones(1)).astype(np.float32),
        arc_t_ns=arc_t, arc_m=arc, ts_t_ns=np.asarray(ts.t_ns, dtype=np.int64), label_cfg=label_cfg,
        noise_rms=noise_rms,
        window_wavelet=(cfg.wavelet_2d_name, cfg.wavelet_2d_level)
        if cfg.wavelet_enabled and cfg.wavelet_mode == "window" else None,
    )
    return SequencePairs(
        name=sequence.name,
        site=sequence.site,
        windows=normalise_window(np.stack(windows)).astype(np.float16),
        prev_idx=np.array(prev_idx, dtype=np.int64),
        curr_idx=np.array(curr_idx, dtype=np.int64),
        pair_index=np.array([p.pair_index for p in pairs], dtype=np.int64),
        t_prev_ns=t_prev,
        t_curr_ns=t_curr,
        labels=label_intervals(sequence, t_prev, t_curr, label_cfg),
        stream=stream,
    )


def find_sequence_folders(paths: Iterable[Path | str]) -> list[Path]:
    """Sequence folders named by `paths`: each a ``*-cmu-gpr`` folder or a folder holding some.

    Sorted by name within each parent; DatasetError when a path holds none.
    """
    out: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir() and path.name.endswith(FOLDER_SUFFIX):
            out.append(path)
            continue
        found = sorted(p for p in path.glob(f"*{FOLDER_SUFFIX}") if p.is_dir()) if path.is_dir() else []
        if not found:
            raise DatasetError(f"{path}: not a CMU-GPR sequence folder and holds none (*{FOLDER_SUFFIX})")
        out += found
    return out


def _sequence_pairs(folder: Path, preproc, labels: LabelConfig | None, overrides: dict | None) -> SequencePairs:
    """`pairs_from_sequence` of one folder (module level, so that worker processes can run it)."""
    from bag_convert.csv_io import read_sequence
    from gpr_preproc.config import PreprocConfig

    seq = read_sequence(folder)
    cfg = PreprocConfig.for_site(seq.site, **overrides) if overrides else preproc
    return pairs_from_sequence(seq, preproc=cfg, labels=labels)


def load_pairs(
    folders: Sequence[Path | str], *, preproc=None, labels: LabelConfig | None = None, progress: bool = False,
    preproc_overrides: Mapping[str, object] | None = None, workers: int = 1,
) -> list[SequencePairs]:
    """`pairs_from_sequence` for every folder (read with `bag_convert.csv_io.read_sequence`), in order.

    ``preproc_overrides`` (field -> value) change the site's preprocessing preset of each sequence
    (``PreprocConfig.for_site(site, **overrides)``); ``preproc`` (one config for all) is the alternative.
    ``workers`` > 1 preprocesses that many sequences at once, each in its own process (`gpr_training.jobs`).
    """
    from gpr_training.jobs import run_jobs

    items = [Path(f) for f in folders]
    overrides = dict(preproc_overrides) if preproc_overrides else None
    return run_jobs(_sequence_pairs, [(f, preproc, labels, overrides) for f in items], names=[f.name for f in items],
                    jobs=workers, progress=progress, desc="pairs")
