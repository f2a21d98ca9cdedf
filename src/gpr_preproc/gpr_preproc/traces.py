"""What a usable trace is, and where a trace stream splits into gap-free segments.

A trace is usable when its samples are a 1-D numeric array of ``cfg.n_samples`` finite values
and its stamp (int nanoseconds) is later than the previous accepted stamp. A gap is a stamp
step strictly greater than ``cfg.gap_threshold_s`` (an absolute threshold, default 0.25 s = 5
nominal intervals at 20 traces/s): the trace after it starts a new segment and nothing is
glued across it. Streaming and batch use these same functions.
"""

from __future__ import annotations

import numbers

import numpy as np

from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import MalformedTraceError, PreprocError


def check_stamp(t_ns: object, prev_t_ns: int | None, *, where: str = "trace") -> int:
    """The stamp as a Python int; raises MalformedTraceError unless it is an int after `prev_t_ns`."""
    if isinstance(t_ns, bool) or not isinstance(t_ns, numbers.Integral):
        raise MalformedTraceError("wrong_type", f"{where}: stamp must be int nanoseconds, got {t_ns!r}")
    t = int(t_ns)
    if prev_t_ns is not None and t <= prev_t_ns:
        raise MalformedTraceError(
            "stamp_backwards",
            f"{where}: stamp {t} ns is not after the previous accepted stamp {prev_t_ns} ns "
            f"(step {t - prev_t_ns} ns)",
        )
    return t


def check_samples(counts: object, cfg: PreprocConfig, *, where: str = "trace") -> np.ndarray:
    """The samples as a 1-D array ``(S,)``; raises MalformedTraceError naming the problem."""
    try:
        x = np.asarray(counts)
    except (TypeError, ValueError) as exc:
        raise MalformedTraceError("wrong_type", f"{where}: samples are not an array ({exc})") from None
    if x.dtype.kind not in "iuf":
        raise MalformedTraceError(
            "wrong_type", f"{where}: samples must be integer or float, got dtype {x.dtype}"
        )
    if x.ndim != 1:
        raise MalformedTraceError("wrong_shape", f"{where}: samples must be 1-D, got shape {x.shape}")
    if x.shape[0] != cfg.n_samples:
        raise MalformedTraceError(
            "wrong_length", f"{where}: {x.shape[0]} samples, expected {cfg.n_samples}"
        )
    if x.dtype.kind == "f":
        bad = ~np.isfinite(x)
        if bad.any():
            first = int(np.argmax(bad))
            raise MalformedTraceError(
                "non_finite",
                f"{where}: {int(bad.sum())} non-finite sample(s), first at sample {first} ({x[first]})",
            )
    return x


def check_sequence(
    t_ns: np.ndarray, counts: np.ndarray, cfg: PreprocConfig, *, drop_bad: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate a whole sequence: ``t_ns (N,)`` int, ``counts (N, S)``.

    Returns ``(t_ns (M,) int64, counts (M, S), kept (N,) bool)``. With ``drop_bad=False`` the
    first bad trace raises MalformedTraceError naming its index; with ``drop_bad=True`` bad
    traces are dropped by the rules a `StreamingPreprocessor` applies one trace at a time
    (a stamp is compared with the previous *kept* stamp), so batch and streaming keep the same.
    """
    t = np.asarray(t_ns)
    x = np.asarray(counts)
    if t.ndim != 1 or t.dtype.kind not in "iu":
        raise PreprocError(f"stamps must be a 1-D int64 array of nanoseconds, got {t.dtype} {t.shape}")
    if x.dtype.kind not in "iuf":
        raise PreprocError(f"counts must be integer or float, got dtype {x.dtype}")
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise PreprocError(f"counts must be (N, n_samples) with N = {t.shape[0]} stamps, got shape {x.shape}")
    if x.shape[1] != cfg.n_samples:
        if not drop_bad:
            raise MalformedTraceError(
                "wrong_length", f"counts have {x.shape[1]} samples, expected {cfg.n_samples}"
            )
        return t[:0].astype(np.int64), x[:0], np.zeros(t.shape[0], dtype=bool)
    finite = np.isfinite(x).all(axis=1) if x.dtype.kind == "f" else np.ones(t.shape[0], dtype=bool)
    kept = np.zeros(t.shape[0], dtype=bool)
    prev: int | None = None
    for i in range(t.shape[0]):
        try:
            if not finite[i]:
                check_samples(x[i], cfg, where=f"trace {i}")
            stamp = check_stamp(t[i], prev, where=f"trace {i}")
        except MalformedTraceError:
            if drop_bad:
                continue
            raise
        kept[i] = True
        prev = stamp
    return t[kept].astype(np.int64), x[kept], kept


def is_gap(step_ns: int, cfg: PreprocConfig) -> bool:
    """True when a stamp step starts a new segment: ``step_ns > gap_threshold_s``."""
    return step_ns > cfg.gap_threshold_ns


def segment_bounds(t_ns: np.ndarray, cfg: PreprocConfig) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` index ranges of the gap-free segments of increasing stamps ``(N,)``."""
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(t) > cfg.gap_threshold_ns) + 1
    edges = [0, *cuts.tolist(), t.size]
    return list(zip(edges[:-1], edges[1:], strict=True))
