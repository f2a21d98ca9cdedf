"""Batch preprocessing: a whole trace sequence to a processed B-scan, windows and pairs.

Windows: in each gap-free segment, window m holds the processed traces
``[m*k, m*k + W)`` (W = window_traces, k = pair_step_traces); an incomplete window at a
segment's end is dropped. Pair m (m >= 1) is (window m-1, window m); pair indices count up
from 0 over the whole sequence, across gaps, and ``segment`` says which gap-free segment a
pair belongs to. A window's stamp is the time of its centre trace (`window_stamp_ns`).
Windows are ``(R, W)`` float32: rows are depth samples, columns traces, oldest trace first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpr_preproc import chain, filters
from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import PreprocError
from gpr_preproc.traces import check_sequence, segment_bounds


@dataclass(frozen=True, eq=False)
class BScanPair:
    """Two windows k traces apart, their stamps and geometry.

    ``prev`` and ``curr`` are read-only ``(R, W)`` float32 arrays (rows depth, columns traces).
    """

    pair_index: int
    t_prev_ns: int
    t_curr_ns: int
    prev: np.ndarray
    curr: np.ndarray
    trace_interval_s: float
    segment: int

    @property
    def dt_s(self) -> float:
        """Time between the two window stamps [s]."""
        return (self.t_curr_ns - self.t_prev_ns) * 1e-9


def window_stamp_ns(t_window_ns: np.ndarray) -> int:
    """The stamp of a window: the time of its centre trace, from its stamps ``(W,)``.

    For odd W the stamp of trace (W-1)/2; for even W the midpoint of the two centre traces'
    stamps, rounded down to an integer nanosecond.
    """
    t = np.asarray(t_window_ns)
    a, b = int(t[(t.size - 1) // 2]), int(t[t.size // 2])
    return a + (b - a) // 2


def build_pair(
    pair_index: int, segment: int, block: np.ndarray, t_block_ns: np.ndarray, cfg: PreprocConfig
) -> BScanPair:
    """The pair over ``k + W`` consecutive processed traces ``block (k+W, R)`` with stamps ``(k+W,)``.

    Used by batch and streaming alike; prev is the first W traces, curr the last W.
    """
    W, k = cfg.window_traces, cfg.pair_step_traces
    prev = np.ascontiguousarray(chain.window_chain(block[:W].T, cfg), dtype=np.float32)
    curr = np.ascontiguousarray(chain.window_chain(block[k : k + W].T, cfg), dtype=np.float32)
    prev.setflags(write=False)
    curr.setflags(write=False)
    t = np.asarray(t_block_ns, dtype=np.int64)
    return BScanPair(
        pair_index=pair_index,
        t_prev_ns=window_stamp_ns(t[:W]),
        t_curr_ns=window_stamp_ns(t[k : k + W]),
        prev=prev,
        curr=curr,
        trace_interval_s=float(np.median(np.diff(t))) * 1e-9,
        segment=segment,
    )


def _check_counts(counts: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    x = np.asarray(counts)
    if x.dtype.kind not in "iuf":
        raise PreprocError(f"counts must be integer or float, got dtype {x.dtype}")
    if x.ndim != 2 or x.shape[1] != cfg.n_samples:
        raise PreprocError(f"counts must be (N, {cfg.n_samples}), got shape {x.shape}")
    if x.dtype.kind == "f" and not np.isfinite(x).all():
        row = int(np.argmax(~np.isfinite(x).all(axis=1)))
        raise PreprocError(f"counts: trace {row} has non-finite samples")
    return x


def _process_segment(counts: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """The chain on one gap-free segment, float64, before depth resampling. ``(N, S) -> (N, S)``."""
    x = chain.front_chain(counts, cfg)
    bg = chain.background_weights(cfg)
    if bg is not None:
        x = x - filters.along_track(x, bg)
    x = chain.back_chain(x, cfg)
    gauss = chain.gauss_weights(cfg)
    if gauss is not None:
        x = filters.along_track(x, gauss)
    return x


def preprocess_traces(counts: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """The batch chain (module `gpr_preproc.chain`) for one gap-free segment.

    Shapes: counts ``(N, S)`` int16 counts (or float counts) -> ``(N, S)`` float32 processed
    traces (before the optional depth resampling; `make_pairs` applies that).
    """
    x = _check_counts(counts, cfg)
    if x.shape[0] == 0:
        return np.zeros((0, cfg.n_samples), dtype=np.float32)
    return _process_segment(x, cfg).astype(np.float32)


def window_starts(n_traces: int, cfg: PreprocConfig) -> range:
    """First-trace indices of the complete windows of a segment of `n_traces` traces."""
    last = n_traces - cfg.window_traces
    return range(0, last + 1, cfg.pair_step_traces) if last >= 0 else range(0)


def make_pairs(
    t_ns: np.ndarray,
    counts: np.ndarray,
    cfg: PreprocConfig,
    *,
    drop_bad: bool = False,
    first_pair_index: int = 0,
) -> list[BScanPair]:
    """All pairs of a whole trace sequence, split into gap-free segments at gaps.

    Shapes: t_ns ``(N,)`` int64 nanoseconds, counts ``(N, S)``. Malformed traces raise
    MalformedTraceError, or with ``drop_bad=True`` are dropped exactly as the streaming
    preprocessor drops them. Equals feeding the traces to a fresh `StreamingPreprocessor`
    and calling ``flush()`` at the end.
    """
    t, x, _ = check_sequence(t_ns, counts, cfg, drop_bad=drop_bad)
    pairs: list[BScanPair] = []
    for segment, (start, stop) in enumerate(segment_bounds(t, cfg)):
        processed = chain.depth_chain(_process_segment(x[start:stop], cfg), cfg)
        pairs += segment_pairs(processed, t[start:stop], segment, first_pair_index + len(pairs), cfg)
    return pairs


def segment_pairs(
    processed: np.ndarray, t_ns: np.ndarray, segment: int, first_pair_index: int, cfg: PreprocConfig
) -> list[BScanPair]:
    """Every pair of one processed gap-free segment, ``(n, R)`` traces with stamps ``(n,)``: one per window start
    after the first (curr at that start, prev `pair_step_traces` earlier), numbered from ``first_pair_index``."""
    span = cfg.pair_step_traces + cfg.window_traces
    out = []
    for m, w0 in enumerate(window_starts(len(t_ns), cfg)):
        if m == 0:
            continue
        b0 = w0 - cfg.pair_step_traces
        out.append(build_pair(first_pair_index + len(out), segment, processed[b0 : b0 + span], t_ns[b0 : b0 + span],
                              cfg))
    return out
