"""Benchmark: generating a 180 s synthetic CMU-GPR sequence (simulate + write CSVs and sidecar).

    python bench/bench_simulate.py               # per site, median of 3 runs; target < 10 s on one core
    python bench/bench_simulate.py --benchmark   # also time the whole public benchmark once (target < 120 s)

Runs on one core: BLAS threads are pinned to 1 before numpy loads.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tools"), str(REPO / "src" / "gpr_common")]

from gpr_sim import SimConfig, simulate, write_simulation  # noqa: E402
from gpr_sim.benchmark import load_benchmark  # noqa: E402

TARGET_S = 10.0
BENCHMARK_TARGET_S = 120.0


def time_one(cfg: SimConfig, out: Path) -> tuple[float, float]:
    t0 = time.perf_counter()
    sim = simulate(cfg)
    t1 = time.perf_counter()
    write_simulation(sim, out, overwrite=True)
    return t1 - t0, time.perf_counter() - t1


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--duration", type=float, default=180.0, help="sequence length in s (default 180)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--benchmark", action="store_true",
                        help="also generate the whole public benchmark once")
    args = parser.parse_args()
    print(f"bench_simulate: {args.duration:.0f} s sequences, median of {args.repeats} runs, one core")
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for site in ("gates_g", "nsh_b", "nsh_h"):
            cfg = SimConfig(site=site, seed=1, duration_s=args.duration)
            runs = [time_one(cfg, Path(tmp)) for _ in range(args.repeats)]
            sim_s = statistics.median(r[0] for r in runs)
            write_s = statistics.median(r[1] for r in runs)
            total = statistics.median(r[0] + r[1] for r in runs)
            worst = max(worst, total)
            print(f"  {site:<8} simulate {sim_s:6.2f} s   write {write_s:6.2f} s   total {total:6.2f} s"
                  f"   ({args.duration / total:5.0f}x real time)")
        verdict = "met" if worst < TARGET_S else "MISSED"
        print(f"  slowest site: {worst:.2f} s   target < {TARGET_S:.0f} s: {verdict}")
        if args.benchmark:
            bench = load_benchmark()
            data_s = sum(s.duration_s for s in bench.sequences)
            t0 = time.perf_counter()
            for spec in bench.sequences:
                write_simulation(simulate(spec.config()), Path(tmp) / "benchmark", overwrite=True)
            elapsed = time.perf_counter() - t0
            ok = "met" if elapsed < BENCHMARK_TARGET_S else "MISSED"
            print(f"  whole benchmark: {len(bench.sequences)} sequences, {data_s:.0f} s of data "
                  f"in {elapsed:.1f} s   target < {BENCHMARK_TARGET_S:.0f} s: {ok}")
    return 0 if worst < TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
