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
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpr_odom.config import LabelConfig
from gpr_odom.errors import DatasetError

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


def normalise_window(x: np.ndarray) -> np.ndarray:
    """Windows ``(..., R, W)`` scaled to unit RMS each (an all-zero window stays zero), float32."""
    a = np.asarray(x, dtype=np.float32)
    rms = np.sqrt(np.mean(np.square(a, dtype=np.float64), axis=(-2, -1), keepdims=True) + 1e-12)
    return (a / rms).astype(np.float32)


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

    def __len__(self) -> int:
        return int(self.pair_index.size)

    def pair(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The two windows of pair i, (R, W) float32 each."""
        prev = self.windows[self.prev_idx[i]].astype(np.float32)
        return prev, self.windows[self.curr_idx[i]].astype(np.float32)


def pairs_from_sequence(sequence, *, preproc=None, labels: LabelConfig | None = None) -> SequencePairs:
    """Preprocess a `CmuGprSequence`, cut its pairs and label them.

    ``preproc`` is a `gpr_preproc.config.PreprocConfig`; by default the preset of the sequence's site.
    """
    from gpr_preproc.bscan import make_pairs
    from gpr_preproc.config import PreprocConfig

    cfg = preproc if preproc is not None else PreprocConfig.for_site(sequence.site)
    label_cfg = labels if labels is not None else LabelConfig()
    pairs = make_pairs(sequence.gpr.t_ns, sequence.gpr.counts, cfg, drop_bad=True)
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


def load_pairs(
    folders: Sequence[Path | str], *, preproc=None, labels: LabelConfig | None = None, progress: bool = False
) -> list[SequencePairs]:
    """`pairs_from_sequence` for every folder (read with `bag_convert.csv_io.read_sequence`)."""
    from bag_convert.csv_io import read_sequence

    items = list(folders)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="pairs", unit="seq", leave=False)
    return [pairs_from_sequence(read_sequence(Path(f)), preproc=preproc, labels=labels) for f in items]
