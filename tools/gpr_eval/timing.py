"""One way to time a benchmark stage: repeats of timed calls, wall and CPU time, medians, a table and a JSON dict.

    from gpr_eval.timing import format_table, time_block, time_calls
    push = time_calls("push", lambda i: proc.push(t_ns[i], counts[i]), 3600, repeats=5, per="trace", setup=reset)
    chain = time_block("preprocess_traces", lambda r: preprocess_traces(counts, cfg), repeats=5, per="run")
    print(format_table([push, chain]))
    push.summary()     # {"per": "trace", "repeats": 5, "calls": 3600, "wall_ms": {"p50": ..., "p99": ...}, ...}

A `Timing` holds, for R repeats of N timed calls, each call's wall time (``time.perf_counter_ns``) and the
process's CPU time over the same call (``time.process_time_ns``, every thread of the process: less disturbed than
wall time when other jobs share the machine), both as (R, N) arrays in ms per item (a call may cover ``items``
items, e.g. a batch of 64 pairs). Per repeat it has p50, p99, max and mean over the N calls; `summary` gives the
median over the repeats of each, the figure a benchmark reports.

One thread: BLAS and OpenMP read ``OMP_NUM_THREADS`` and the like when numpy first loads, so whoever wants one
thread sets them to 1 before importing numpy (`gpr-loc bench --stage` does); `torch_threads` sets torch's.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

STATS = ("p50", "p99", "max", "mean")


@dataclass(frozen=True)
class Timing:
    """Wall and CPU times [ms per item] of R repeats of N calls: ``wall_ms`` and ``cpu_ms`` (R, N)."""

    name: str
    wall_ms: np.ndarray
    cpu_ms: np.ndarray
    per: str = "call"
    items: int = 1

    @property
    def repeats(self) -> int:
        return int(self.wall_ms.shape[0])

    @property
    def calls(self) -> int:
        return int(self.wall_ms.shape[1])

    def per_repeat(self, clock: str, stat: str) -> np.ndarray:
        """One statistic (`STATS`) of one clock ("wall" or "cpu") over each repeat's calls: (R,) [ms]."""
        x = self.wall_ms if clock == "wall" else self.cpu_ms
        if stat == "p50":
            return np.percentile(x, 50, axis=1)
        if stat == "p99":
            return np.percentile(x, 99, axis=1)
        if stat == "max":
            return x.max(axis=1)
        if stat == "mean":
            return x.mean(axis=1)
        raise ValueError(f"unknown statistic {stat!r} (known: {', '.join(STATS)})")

    def median(self, clock: str, stat: str) -> float:
        """The median over the repeats of `per_repeat` [ms]."""
        return float(np.median(self.per_repeat(clock, stat)))

    def total_s(self, clock: str = "wall") -> float:
        """The median over the repeats of a repeat's whole time [s] (every call, every item)."""
        x = self.wall_ms if clock == "wall" else self.cpu_ms
        return float(np.median(x.sum(axis=1))) * self.items * 1e-3

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures: the medians over the repeats [ms per item], each repeat's p50 and mean, totals [s]."""
        out: dict[str, Any] = {"per": self.per, "repeats": self.repeats, "calls": self.calls, "items": self.items}
        for clock in ("wall", "cpu"):
            out[f"{clock}_ms"] = {stat: self.median(clock, stat) for stat in STATS}
            out[f"{clock}_total_s"] = self.total_s(clock)
        out["per_repeat_wall_ms"] = {s: [float(v) for v in self.per_repeat("wall", s)] for s in ("p50", "mean")}
        return out


def from_samples(name: str, wall_ms: Sequence[Sequence[float]], cpu_ms: Sequence[Sequence[float]], *,
                 per: str = "call") -> Timing:
    """A `Timing` from times measured elsewhere (e.g. an estimator's own record): one list [ms] per repeat, all
    repeats of equal length."""
    wall, cpu = np.asarray(wall_ms, dtype=float), np.asarray(cpu_ms, dtype=float)
    if wall.ndim != 2 or wall.shape != cpu.shape or wall.size == 0:
        raise ValueError(f"{name}: wall and CPU times must be equal, non-empty (repeats, calls) arrays, "
                         f"got {wall.shape} and {cpu.shape}")
    return Timing(name, wall, cpu, per=per)


def time_calls(name: str, call: Callable[[int], object], n_calls: int, *, repeats: int, per: str = "call",
               warmup: int = 0, setup: Callable[[], object] | None = None) -> Timing:
    """Time ``call(i)`` for i in range(n_calls), ``repeats`` times; ``setup()`` runs untimed before each repeat,
    ``warmup`` untimed calls (i = 0, 1, ...) before the first."""
    if n_calls < 1 or repeats < 1:
        raise ValueError(f"{name}: need at least one call and one repeat, got {n_calls} and {repeats}")
    for i in range(warmup):
        call(i % n_calls)
    wall = np.empty((repeats, n_calls))
    cpu = np.empty((repeats, n_calls))
    clock, cpu_clock = time.perf_counter_ns, time.process_time_ns
    for r in range(repeats):
        if setup is not None:
            setup()
        for i in range(n_calls):
            c0, t0 = cpu_clock(), clock()
            call(i)
            wall[r, i], cpu[r, i] = clock() - t0, cpu_clock() - c0
    return Timing(name, wall * 1e-6, cpu * 1e-6, per=per)


def time_block(name: str, block: Callable[[int], object], *, repeats: int, items: int = 1, per: str = "run",
               setup: Callable[[], object] | None = None) -> Timing:
    """Time ``block(r)`` once per repeat r; it covers ``items`` items, and the times are per item."""
    if repeats < 1 or items < 1:
        raise ValueError(f"{name}: need at least one repeat and one item, got {repeats} and {items}")
    wall = np.empty((repeats, 1))
    cpu = np.empty((repeats, 1))
    for r in range(repeats):
        if setup is not None:
            setup()
        c0, t0 = time.process_time_ns(), time.perf_counter_ns()
        block(r)
        wall[r, 0], cpu[r, 0] = time.perf_counter_ns() - t0, time.process_time_ns() - c0
    return Timing(name, wall * 1e-6 / items, cpu * 1e-6 / items, per=per, items=items)


def format_table(timings: Sequence[Timing], *, title: str | None = None) -> str:
    """A fixed-width table: per timing its repeats x calls, wall p50 / p99 / max / mean and CPU p50 / mean [ms per
    item], medians over the repeats."""
    width = max([24, *(len(t.name) for t in timings)])
    per = max([8, *(len(t.per) for t in timings)])
    head = (f"  {'timed':<{width}} {'per':<{per}} {'runs':>9} {'wall p50':>9} {'p99':>9} {'max':>9} {'mean':>9} "
            f"{'cpu p50':>9} {'mean':>9}  [ms]")
    lines = [title] if title else []
    lines.append(head)
    for t in timings:
        cells = " ".join(f"{t.median('wall', s):9.3f}" for s in STATS)
        lines.append(f"  {t.name:<{width}} {t.per:<{per}} {f'{t.repeats}x{t.calls}':>9} {cells} "
                     f"{t.median('cpu', 'p50'):9.3f} {t.median('cpu', 'mean'):9.3f}")
    return "\n".join(lines)


def verdict(value: float, target: float, *, below: bool = True) -> dict[str, Any]:
    """A target check for the JSON: the value, the target, and whether it is met (below, or at least, the target)."""
    met = value < target if below else value >= target
    return {"value": float(value), "target": float(target), "met": bool(met)}


@contextlib.contextmanager
def one_core(cpu: int | None = None) -> Iterator[int | None]:
    """Pin this process to one core (``cpu``, default the last allowed one) and restore its affinity after;
    yields the core (None where the platform cannot pin)."""
    if not hasattr(os, "sched_setaffinity"):
        yield None
        return
    before = os.sched_getaffinity(0)
    core = cpu if cpu is not None else max(before)
    os.sched_setaffinity(0, {core})
    try:
        yield core
    finally:
        os.sched_setaffinity(0, before)


@contextlib.contextmanager
def torch_threads(n: int = 1) -> Iterator[None]:
    """torch's intra-op threads set to ``n`` inside, restored after."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)
