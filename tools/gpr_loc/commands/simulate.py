"""`gpr-loc simulate`: write synthetic CMU-GPR sequences (four CSVs + a truth sidecar each)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from bag_convert.schema import SITES
from gpr_sim.benchmark import SPLITS, load_benchmark
from gpr_sim.config import SimConfig
from gpr_sim.errors import SimError
from gpr_sim.sequence import sequence_name, simulate_to
from gpr_sim.truth import truth_path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Write one synthetic sequence OUT/<time_s>-<time_ns>-<site>-cmu-gpr/ in the CMU-GPR format, "
        "with its truth sidecar OUT/<folder>.truth.npz; or, with --benchmark, every sequence of the "
        "public benchmark split(s). The same arguments always give byte-identical files."
    )
    parser.add_argument("--site", choices=SITES, help="site to simulate")
    parser.add_argument("--seed", type=int, help="seed of layout, trajectory and noise (>= 0)")
    parser.add_argument("--duration", type=float, default=180.0, metavar="S", help="seconds (default 180)")
    parser.add_argument("--benchmark", choices=(*SPLITS, "all"),
                        help="generate the benchmark's train, val or test split (or all) instead of one sequence")
    parser.add_argument("--benchmark-file", type=Path, default=None, metavar="YAML",
                        help="benchmark definition (default: the one shipped with gpr_sim)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--force", action="store_true", help="overwrite sequences that exist")
    what.add_argument("--skip-existing", action="store_true",
                      help="leave sequences that exist (folder and sidecar) alone")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def _configs(args: argparse.Namespace) -> list[SimConfig]:
    if args.benchmark:
        if args.site is not None or args.seed is not None:
            raise SimError("--benchmark generates whole splits: leave out --site and --seed")
        bench = load_benchmark(args.benchmark_file)
        split = None if args.benchmark == "all" else args.benchmark
        return [s.config() for s in bench.select(split=split)]
    if args.site is None or args.seed is None:
        raise SimError("give --site and --seed (or --benchmark SPLIT)")
    return [SimConfig(site=args.site, seed=args.seed, duration_s=args.duration)]


def main(args: argparse.Namespace) -> int:
    configs = _configs(args)
    many = len(configs) > 1
    bar = tqdm(configs, desc="sequences", unit="seq", disable=args.no_progress or not many, file=sys.stderr)
    for cfg in bar:
        folder = args.out / sequence_name(cfg)
        if args.skip_existing and folder.is_dir() and truth_path(folder).is_file():
            print(f"{folder} (exists)")
            continue
        written = simulate_to(args.out, cfg, overwrite=args.force, progress=not (args.no_progress or many))
        print(written)
    return 0
