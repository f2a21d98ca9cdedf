"""Benchmark of the offline pipeline (gpr_eval): real-time factor per stage and in total.

Run: ``python bench/bench_eval.py [--sites gates_g nsh_b nsh_h] [--repeats 3] [--jobs 2]``
(from the repository root; the benchmark's test sequences are generated into data/benchmark
when missing). Each repeat evaluates the first test sequence of every chosen site in every
mode with ``--jobs`` worker processes; the figures are the medians over the repeats.
Target (issue 9): at least 20x faster than real time on 2 cores.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

TARGET_RTF = 20.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sites", nargs="+", default=["gates_g", "nsh_b", "nsh_h"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"))
    args = parser.parse_args()

    from gpr_eval.bench import offline_benchmark
    from gpr_eval.pipeline import ModelPaths, PipelineConfig
    from gpr_sim.benchmark import load_benchmark
    from gpr_sim.sequence import sequence_name, simulate_to

    folders = []
    for site in args.sites:
        entry = load_benchmark().select(split="test", site=site)[0]
        folder = args.data_dir / sequence_name(entry.config())
        folders.append(folder if folder.is_dir() else simulate_to(args.data_dir, entry.config()))
    runs = [offline_benchmark(folders, PipelineConfig(), ModelPaths(), jobs=args.jobs) for _ in range(args.repeats)]
    med = statistics.median
    data_s = runs[0]["data_s"]
    print(f"offline pipeline, {len(folders)} sequences ({data_s:.0f} s of data), {args.jobs} worker(s), "
          f"median of {args.repeats}:")
    if runs[0]["skipped_modes"]:
        print(f"  modes skipped (no weights): {', '.join(runs[0]['skipped_modes'])}")
    for stage in runs[0]["stage_s"]:
        s = med(r["stage_s"][stage] for r in runs)
        print(f"  {stage:<20} {s:8.2f} s  {data_s / s:8.1f}x real time")
    wall = med(r["wall_s"] for r in runs)
    print(f"  {'total (wall)':<20} {wall:8.2f} s  {data_s / wall:8.1f}x real time   target >= {TARGET_RTF:g}x")


if __name__ == "__main__":
    main()
