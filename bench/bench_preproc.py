"""Benchmark of gpr_preproc: the streaming core per trace and the batch chain on 180 s.

Run: ``python bench/bench_preproc.py`` (from the repository root; it finds src/ itself).
Targets (issue 5): streaming < 1 ms per trace (median, one core); batch chain on a 180 s
sequence (3600 traces at 20 Hz) < 2 s. BLAS/OpenMP are limited to one thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _setup() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    for pkg in ("gpr_common", "gpr_preproc"):
        path = str(ROOT / "src" / pkg)
        if path not in sys.path:
            sys.path.insert(0, path)


def synthetic_sequence(n_traces: int, *, seed: int = 0, rate_hz: float = 20.0):
    """``(t_ns (N,), counts (N, 201) int16)``: airwave, hyperbolas, wow drift, noise."""
    import numpy as np

    rng = np.random.default_rng(seed)
    dt_ns = np.full(n_traces, 1e9 / rate_hz) + rng.normal(0, 1e6, n_traces)
    t_ns = (10**18 + np.cumsum(dt_ns)).astype(np.int64)
    x_m = 0.5 * (t_ns - t_ns[0]) * 1e-9
    t_s = np.arange(201) / 5e9

    def ricker(t: np.ndarray) -> np.ndarray:
        a = (np.pi * 500e6 * t) ** 2
        return (1 - 2 * a) * np.exp(-a)

    traces = np.repeat(3000.0 * ricker(t_s[None, :] - 6e-9), n_traces, axis=0)
    for _ in range(40):
        x0, depth = rng.uniform(x_m[0], x_m[-1]), rng.uniform(0.2, 1.4)
        two_way_s = 2 * np.sqrt(depth**2 + (x_m - x0) ** 2) / 0.1 * 1e-9
        amp = rng.uniform(300, 1200) * np.exp(-((x_m - x0) ** 2) / 0.5)
        traces += amp[:, None] * ricker(t_s[None, :] - 6e-9 - two_way_s[:, None])
    u = np.linspace(-1, 1, 201)
    traces += rng.uniform(-300, 300, (n_traces, 4)) @ np.vstack([u**3, u**2, u, np.ones_like(u)])
    traces += rng.normal(0, 40, traces.shape)
    return t_ns, np.clip(np.round(traces), -32768, 32767).astype(np.int16)


def bench_batch(cfg, t_ns, counts, repeats: int) -> tuple[float, float, int]:
    from gpr_preproc import make_pairs, preprocess_traces

    chain_s, pairs_s = [], []
    n_pairs = 0
    make_pairs(t_ns[:200], counts[:200], cfg)  # warm the design caches
    for _ in range(repeats):
        t0 = time.perf_counter()
        preprocess_traces(counts, cfg)
        chain_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        n_pairs = len(make_pairs(t_ns, counts, cfg))
        pairs_s.append(time.perf_counter() - t0)
    return statistics.median(chain_s), statistics.median(pairs_s), n_pairs


def bench_stream(cfg, t_ns, counts, repeats: int) -> tuple[float, float, float]:
    import numpy as np

    from gpr_preproc import StreamingPreprocessor

    medians, p99s, totals = [], [], []
    for _ in range(repeats):
        proc = StreamingPreprocessor(cfg)
        proc.push(int(t_ns[0]) - 10**10, counts[0])  # warm the caches outside the timing
        proc.reset()
        dts = np.empty(len(t_ns))
        t_all = time.perf_counter()
        for i, (t, c) in enumerate(zip(t_ns.tolist(), counts, strict=True)):
            t0 = time.perf_counter_ns()
            proc.push(t, c)
            dts[i] = time.perf_counter_ns() - t0
        proc.flush()
        totals.append(time.perf_counter() - t_all)
        medians.append(float(np.median(dts)) * 1e-6)
        p99s.append(float(np.percentile(dts, 99)) * 1e-6)
    return statistics.median(medians), statistics.median(p99s), statistics.median(totals)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=180.0, help="sequence length at 20 traces/s")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    _setup()
    from gpr_preproc import PreprocConfig

    n = int(args.seconds * 20)
    t_ns, counts = synthetic_sequence(n, seed=1)
    print(
        f"gpr_preproc benchmark: {n} traces x 201 samples ({args.seconds:g} s at 20 traces/s), "
        f"median of {args.repeats} repeats, one thread"
    )
    configs = {
        "defaults (no background removal)": PreprocConfig(),
        "with background removal (B=51) and resample_rows=128": PreprocConfig(
            background_enabled=True, resample_rows=128
        ),
    }
    for name, cfg in configs.items():
        chain_s, pairs_s, n_pairs = bench_batch(cfg, t_ns, counts, args.repeats)
        med_ms, p99_ms, total_s = bench_stream(cfg, t_ns, counts, args.repeats)
        print(f"\n[{name}]  W={cfg.window_traces} k={cfg.pair_step_traces} -> {n_pairs} pairs")
        print(f"  batch preprocess_traces      {chain_s:8.3f} s")
        verdict = "OK" if pairs_s < 2.0 else "MISSED"
        print(f"  batch make_pairs (chain+pairs) {pairs_s:6.3f} s   target < 2 s   {verdict}")
        verdict = "OK" if med_ms < 1.0 else "MISSED"
        print(f"  streaming push, median       {med_ms:8.3f} ms/trace   target < 1 ms   {verdict}")
        print(f"  streaming push, p99          {p99_ms:8.3f} ms/trace")
        print(f"  streaming whole sequence     {total_s:8.3f} s ({n / total_s:,.0f} traces/s)")


if __name__ == "__main__":
    main()
