"""Benchmark: HVS-Net inference per B-scan pair on one CPU core, every variant.

    .venv/bin/python bench/bench_saliency.py [--repeats 7] [--pairs 200] [--weights-dir DIR]

Times `SaliencyGate.decide` (the node's call: shape and value checks, the network, the
sigmoid and the comparison) on 201 x 64 windows, one pair at a time, torch on one thread.
Uses the shipped weights when they exist (an untrained model of the default architecture
otherwise: the cost is the same). Prints the median over repeats of the mean wall time per
pair, and of the process CPU time (less disturbed when other jobs share the machine).
Target: < 3 ms per pair.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from gpr_saliency.config import VARIANTS, HvsModelConfig
from gpr_saliency.errors import SaliencyWeightsError
from gpr_saliency.inference import SaliencyGate
from gpr_saliency.model import HvsNet, parameter_count
from gpr_saliency.weights import shipped_weights_path

TARGET_MS = 3.0


def make_gate(variant: str, weights_dir: Path | None) -> tuple[SaliencyGate, str]:
    path = weights_dir / f"{variant}.pt" if weights_dir is not None else shipped_weights_path(variant)
    try:
        return SaliencyGate.from_file(path, variant=variant, num_threads=1), "weights " + path.name
    except SaliencyWeightsError:
        torch.manual_seed(0)
        return SaliencyGate(HvsNet(HvsModelConfig(variant=variant)), threshold=0.5), "untrained"


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--weights-dir", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    prev = rng.normal(size=(args.pairs, 201, 64)).astype(np.float32)
    curr = rng.normal(size=(args.pairs, 201, 64)).astype(np.float32)
    medians = {}
    for variant in VARIANTS:
        gate, source = make_gate(variant, args.weights_dir)
        for i in range(20):  # warm-up
            gate.decide(prev[i], curr[i])
        per_pair_ms, cpu_ms = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            for p, c in zip(prev, curr, strict=True):
                gate.decide(p, c)
            per_pair_ms.append(1e3 * (time.perf_counter() - t0) / args.pairs)
            cpu_ms.append(1e3 * (time.process_time() - c0) / args.pairs)
        median = statistics.median(per_pair_ms)
        medians[variant] = median
        print(
            f"{variant.upper():4s} ({source}, {parameter_count(gate.model):,} parameters): median "
            f"{median:.2f} ms per pair on 1 thread, CPU time {statistics.median(cpu_ms):.2f} ms "
            f"(runs: {', '.join(f'{t:.2f}' for t in per_pair_ms)}; target < {TARGET_MS:g} ms)"
        )
    slowest = max(medians, key=medians.get)
    verdict = "all variants meet" if medians[slowest] < TARGET_MS else f"{slowest.upper()} MISSES"
    print(f"{verdict} the {TARGET_MS:g} ms target (slowest: {slowest.upper()} {medians[slowest]:.2f} ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
