"""Benchmark of gpr_odom: GPR-OdomNet inference per B-scan pair on one core.

Run: ``python bench/bench_odom.py [--weights FILE] [--repeats 7] [--pairs 200]`` from the
repository root (it finds src/ itself). Times `OdomEstimator.estimate` (one pair, as the node
calls it: shape checks, torch forward, variance) with torch and BLAS limited to one thread,
and, for context, `estimate_batch` per pair. Prints the median over repeats of the per-pair
median (and the best repeat: on a shared machine the median measures the neighbours too).
Target (issue 6): < 5 ms per pair on one core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_MS = 5.0


def _setup() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    for pkg in ("gpr_common", "gpr_odom"):
        path = str(ROOT / "src" / pkg)
        if path not in sys.path:
            sys.path.insert(0, path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=None, help="weights file (default: the shipped ones)")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--pairs", type=int, default=200, help="pairs timed per repeat")
    args = parser.parse_args()
    _setup()
    import numpy as np
    import torch

    from gpr_odom.inference import OdomEstimator

    torch.set_num_threads(1)
    est = OdomEstimator.from_file(args.weights, site="nsh_b", num_threads=1)
    rng = np.random.default_rng(0)
    shape = (args.pairs, est.rows, est.window_traces)
    prev = rng.normal(0.0, 1.0, shape).astype(np.float32)
    curr = rng.normal(0.0, 1.0, shape).astype(np.float32)
    for i in range(10):
        est.estimate(prev[i], curr[i])
    single, batched = [], []
    for _ in range(args.repeats):
        times = []
        for i in range(args.pairs):
            t0 = time.perf_counter()
            est.estimate(prev[i], curr[i])
            times.append(time.perf_counter() - t0)
        single.append(statistics.median(times) * 1e3)
        t0 = time.perf_counter()
        est.estimate_batch(prev, curr, batch_size=64)
        batched.append((time.perf_counter() - t0) / args.pairs * 1e3)
    one = statistics.median(single)
    print(f"GPR-OdomNet {est.model_id}: windows {est.rows}x{est.window_traces}, "
          f"torch {torch.__version__}, 1 thread, load average {os.getloadavg()[0]:.1f}")
    print(f"  per pair, one at a time (node): median {one:.2f} ms, best repeat {min(single):.2f} ms "
          f"(repeats: {', '.join(f'{t:.2f}' for t in single)})")
    print(f"  per pair, batches of 64:        median {statistics.median(batched):.2f} ms")
    print(f"  target < {TARGET_MS:.0f} ms per pair: {'met' if one < TARGET_MS else 'NOT met'} (median)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
