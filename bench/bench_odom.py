"""Benchmark of gpr_odom: GPR-OdomNet inference per B-scan pair on one core.

Run: ``python bench/bench_odom.py [--weights FILE] [--repeats 7] [--pairs 200]`` from the
repository root (it finds src/ itself). Times `OdomEstimator.estimate` (one pair, as the node
calls it: shape checks, torch forward, variance) with torch and BLAS limited to one thread,
and, for context, `estimate_batch` per pair. Prints the median over repeats of the per-pair
median (and the best repeat: on a shared machine the median measures the neighbours too).
Target (issue 6): < 5 ms per pair on one core.

With ``--train-threads N [N ...]`` it also times one training step (forward, backward and AdamW on
a batch of ``TrainConfig.batch_size`` random pairs) with each number of torch threads: the median
over repeats, so the choice of `TrainConfig.num_threads` can be checked on the machine at hand.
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
    parser.add_argument("--train-threads", type=int, nargs="*", default=[], metavar="N",
                        help="also time a training step with each of these torch thread counts")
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
    if args.train_threads:
        _time_training_steps(args.train_threads, args.repeats, est.rows, est.window_traces)
    return 0


def _time_training_steps(threads: list[int], repeats: int, rows: int, window_traces: int) -> None:
    import numpy as np
    import torch

    from gpr_odom.model import GprOdomNet
    from gpr_training.odom.config import TrainConfig

    batch = TrainConfig().batch_size
    rng = np.random.default_rng(1)
    prev = torch.from_numpy(rng.normal(0.0, 1.0, (batch, rows, window_traces)).astype(np.float32))
    curr = torch.from_numpy(rng.normal(0.0, 1.0, (batch, rows, window_traces)).astype(np.float32))
    target = torch.from_numpy(rng.uniform(0.0, 0.5, batch).astype(np.float32))
    print(f"training step, batch of {batch} pairs, load average {os.getloadavg()[0]:.1f}:")
    base = None
    for n in threads:
        torch.set_num_threads(n)
        torch.manual_seed(0)
        model = GprOdomNet().train()
        opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
        times = []
        for i in range(repeats + 2):
            t0 = time.perf_counter()
            loss = torch.sqrt(torch.mean((model(prev, curr) - target) ** 2))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if i >= 2:  # the first steps allocate
                times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        base = base if base is not None else med
        print(f"  {n} thread(s): median {med * 1e3:.0f} ms per step ({base / med:.2f}x the first)")


if __name__ == "__main__":
    sys.exit(main())
