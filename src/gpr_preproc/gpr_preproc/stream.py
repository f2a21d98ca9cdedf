"""Streaming preprocessing for the node: one trace in, zero or more B-scan pairs out.

Gives the same pairs as `gpr_preproc.bscan.make_pairs` on the same traces (to float
rounding), with bounded memory: a ring of 2r+1 traces per along-track filter, a ring of
k + W processed traces for the windows, and the stamps of the traces in flight.

Look-ahead (defined once in `gpr_preproc.chain`): trace i is final when trace
``i + lookahead_traces`` has arrived, ``lookahead_traces = r_background + r_gauss``. With the
defaults (Gaussian sigma 1 trace, truncate 3, no background removal) that is 3 traces =
0.15 s at 20 traces/s; with background removal over B = 51 traces, 28 traces = 1.4 s. A pair
is emitted by the push of raw trace ``m*k + W - 1 + lookahead_traces`` of its segment, i.e.
``W/2 + lookahead_traces`` traces after its current window's stamp.

Segment-mode zero time holds a segment's first ``zero_time_hold_traces`` traces (after the
linear filters, at most a window) until their mean trace gives the segment's shift; no pair is
emitted later for it.

Segment ends: a gap (stamp step > gap_threshold_s) or `flush()` finishes the segment the way
batch processing ends it (edge replication in the along-track filters, incomplete windows
dropped); the trace after a gap, or the first one after a flush, starts segment + 1. Pair
indices keep counting across segments.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from gpr_preproc import chain
from gpr_preproc.bscan import BScanPair, build_pair
from gpr_preproc.config import PreprocConfig
from gpr_preproc.traces import check_samples, check_stamp, is_gap


class _CentredStage:
    """A centred weighted sum over 2r+1 traces with edge replication at the segment ends.

    Output i is ``sum_j w[j] * x[clip(i + j - r, 0, last)]`` (or ``x[i]`` minus it), the same
    as `gpr_preproc.filters.along_track`; it is produced once trace i + r (or the segment
    end) has arrived.
    """

    def __init__(self, weights: np.ndarray, n_cols: int, *, subtract: bool) -> None:
        self._w = np.asarray(weights, dtype=np.float64)
        self._r = (len(self._w) - 1) // 2
        self._buf = np.zeros((len(self._w), n_cols))
        self._subtract = subtract
        self._offsets = np.arange(-self._r, self._r + 1)
        self.clear()

    def clear(self) -> None:
        self._n_in = 0
        self._n_out = 0

    def push(self, row: np.ndarray) -> list[np.ndarray]:
        self._buf[self._n_in % len(self._w)] = row
        self._n_in += 1
        out = []
        while self._n_out + self._r < self._n_in:
            out.append(self._output(self._n_out))
            self._n_out += 1
        return out

    def finish(self) -> list[np.ndarray]:
        out = [self._output(i) for i in range(self._n_out, self._n_in)]
        self.clear()
        return out

    def _output(self, i: int) -> np.ndarray:
        idx = np.clip(i + self._offsets, 0, self._n_in - 1) % len(self._w)
        acc = self._w @ self._buf[idx]
        return self._buf[i % len(self._w)] - acc if self._subtract else acc


class _Windows:
    """The last k + W processed traces of a segment; yields a pair when a window completes."""

    def __init__(self, cfg: PreprocConfig) -> None:
        self._cfg = cfg
        self._span = cfg.pair_step_traces + cfg.window_traces
        self._rows = np.zeros((self._span, cfg.rows))
        self._t_ns = np.zeros(self._span, dtype=np.int64)
        self.clear()

    def clear(self) -> None:
        self._n = 0

    def add(self, row: np.ndarray, t_ns: int, *, pair_index: int, segment: int) -> BScanPair | None:
        W, k = self._cfg.window_traces, self._cfg.pair_step_traces
        self._rows[self._n % self._span] = row
        self._t_ns[self._n % self._span] = t_ns
        self._n += 1
        done = self._n - W  # first trace of the window that this trace completes
        if done < k or done % k:
            return None
        idx = np.arange(self._n - self._span, self._n) % self._span
        return build_pair(pair_index, segment, self._rows[idx], self._t_ns[idx], self._cfg)


class StreamingPreprocessor:
    """Trace-by-trace preprocessing with the batch chain's windows and pairs.

    ``push(t_ns, counts)`` validates one trace (raising MalformedTraceError, a PreprocError,
    without touching any state when it is malformed) and returns the pairs it completes;
    ``flush()`` ends the stream; ``reset()`` forgets everything.
    """

    def __init__(self, cfg: PreprocConfig) -> None:
        self._cfg = cfg
        bg = chain.background_weights(cfg)
        gauss = chain.gauss_weights(cfg)
        self._bg = None if bg is None else _CentredStage(bg, cfg.n_samples, subtract=True)
        self._gauss = None if gauss is None else _CentredStage(gauss, cfg.n_samples, subtract=False)
        self._windows = _Windows(cfg)
        self._stamps: deque[int] = deque()  # stamps of the segment's traces not yet final
        self._segment_mode = cfg.zero_time_enabled and cfg.zero_time_mode == "segment"
        self._held: list[np.ndarray] = []  # segment mode: the first traces, until the shift is known
        self.reset()

    @property
    def config(self) -> PreprocConfig:
        return self._cfg

    @property
    def lookahead_traces(self) -> int:
        """Traces that must arrive after trace i before trace i is final (`chain.lookahead_traces`)."""
        return chain.lookahead_traces(self._cfg)

    def lookahead_s(self, *, trace_rate_hz: float | None = None) -> float:
        """The look-ahead in seconds at `trace_rate_hz` (default: the config's nominal rate)."""
        return chain.lookahead_s(self._cfg, trace_rate_hz=trace_rate_hz)

    @property
    def segment(self) -> int:
        """Index of the segment the next trace joins (unless it comes after a gap)."""
        return self._segment

    @property
    def gap_count(self) -> int:
        """Gaps seen since construction or the last reset."""
        return self._gaps

    @property
    def next_pair_index(self) -> int:
        return self._pair_index

    @property
    def last_stamp_ns(self) -> int | None:
        """Stamp of the last accepted trace (None before the first)."""
        return self._last_t_ns

    def reset(self, *, keep_indices: bool = False) -> None:
        """Forget all traces; with ``keep_indices`` pair indices and segments keep counting."""
        had_traces = getattr(self, "_seg_traces", 0) > 0
        self._clear_segment()
        self._last_t_ns: int | None = None
        if not keep_indices:
            self._pair_index = 0
            self._segment = 0
            self._gaps = 0
        elif had_traces:
            self._segment += 1

    def push(self, t_ns: int, counts: np.ndarray) -> list[BScanPair]:
        """Add one trace ``counts (S,)`` stamped `t_ns` [int ns]; returns the pairs it completes.

        A stamp step above gap_threshold_s first finishes the current segment (its last pairs
        come first in the returned list). Raises MalformedTraceError (``.reason``: wrong_length,
        wrong_shape, wrong_type, non_finite, stamp_backwards) before any state changes, so the
        caller can drop the trace, count it and go on.
        """
        x = check_samples(counts, self._cfg)
        t = check_stamp(t_ns, self._last_t_ns)
        out: list[BScanPair] = []
        if self._last_t_ns is not None and is_gap(t - self._last_t_ns, self._cfg):
            out.extend(self._finish_segment())
            self._gaps += 1
        self._last_t_ns = t
        self._seg_traces += 1
        self._stamps.append(t)
        if not self._segment_mode:
            return out + self._after_front(chain.front_chain(x, self._cfg))
        linear = chain.front_linear(x, self._cfg)
        if self._shift is not None:
            return out + self._after_front(chain.zero_time(linear, self._cfg, shift=self._shift))
        self._held.append(linear)
        if len(self._held) >= self._cfg.zero_time_hold_traces:
            out.extend(self._release_held())
        return out

    def _release_held(self) -> list[BScanPair]:
        """Segment mode: the shift from the held first traces, then those traces down the chain."""
        if not self._held:
            return []
        held = np.stack(self._held)
        self._held.clear()
        self._shift = chain.segment_shift(held, self._cfg)
        out: list[BScanPair] = []
        for row in chain.zero_time(held, self._cfg, shift=self._shift):
            out.extend(self._after_front(row))
        return out

    def _after_front(self, front: np.ndarray) -> list[BScanPair]:
        out: list[BScanPair] = []
        for row in self._bg.push(front) if self._bg is not None else [front]:
            out.extend(self._after_background(row))
        return out

    def flush(self) -> list[BScanPair]:
        """End of stream: finish the current segment as batch does; the next trace starts a new one.

        The last stamp is kept, so a later trace must still be newer (`reset` forgets it).
        """
        return self._finish_segment()

    # --- internals -------------------------------------------------------------------

    def _after_background(self, row: np.ndarray) -> list[BScanPair]:
        back = chain.back_chain(row, self._cfg)
        rows = self._gauss.push(back) if self._gauss is not None else [back]
        return [p for r in rows if (p := self._final(r)) is not None]

    def _final(self, row: np.ndarray) -> BScanPair | None:
        pair = self._windows.add(
            chain.depth_chain(row, self._cfg),
            self._stamps.popleft(),
            pair_index=self._pair_index,
            segment=self._segment,
        )
        if pair is not None:
            self._pair_index += 1
        return pair

    def _finish_segment(self) -> list[BScanPair]:
        out: list[BScanPair] = self._release_held()
        if self._bg is not None:
            for row in self._bg.finish():
                out.extend(self._after_background(row))
        if self._gauss is not None:
            for row in self._gauss.finish():
                if (p := self._final(row)) is not None:
                    out.append(p)
        if self._seg_traces:
            self._segment += 1
        self._clear_segment()
        return out

    def _clear_segment(self) -> None:
        for stage in (self._bg, self._gauss):
            if stage is not None:
                stage.clear()
        self._windows.clear()
        self._stamps.clear()
        self._held.clear()
        self._shift: int | None = None
        self._seg_traces = 0
