"""Benchmark: CMU-GPR CSV folder -> rosbag2 (mcap), a generated 180 s sequence.

    .venv/bin/python bench/bench_bag_convert.py [--repeats 3] [--storage mcap]

Prints messages per second (median over repeats) for the whole conversion: reading and
validating the four CSVs, building and serializing every message, writing the bag.
Target: 50k messages/s or better.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from bag_convert.convert import convert_sequence
from gpr_sim import SimConfig, simulate_to


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    parser.add_argument("--duration", type=float, default=180.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        seq = simulate_to(Path(tmp), SimConfig(site="nsh_b", seed=3, duration_s=args.duration))
        rates, seconds = [], []
        for i in range(args.repeats):
            t0 = time.perf_counter()
            summary = convert_sequence(seq, Path(tmp) / f"bag{i}", storage=args.storage, progress=False)
            seconds.append(time.perf_counter() - t0)
            rates.append(sum(summary.counts.values()) / seconds[-1])
    n = sum(summary.counts.values())
    print(f"bag-convert {args.duration:g} s sequence, {n} messages, {args.storage}: "
          f"median {statistics.median(seconds):.2f} s = {statistics.median(rates) / 1e3:.1f}k messages/s "
          f"(runs: {', '.join(f'{r / 1e3:.1f}k' for r in rates)}; target >= 50k/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
