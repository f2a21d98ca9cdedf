"""`gpr-loc demo`: the main job of `make demo`.

The public test split (generated into data/benchmark when missing) through the offline
pipeline in the three modes, then one of its sequences replayed through the launched node
graph in every mode (the online check), then Table II printed and the README's results
section rewritten from the same results.json. It is `gpr-loc evaluate` with these choices:

    gpr-loc evaluate --online --online-select SEQUENCE --online-rate RATE --readme README.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gpr_loc.commands import evaluate

#: The test sequence the online check replays: nsh_h, the first test seed.
ONLINE_SITE, ONLINE_SEED = "nsh_h", 901


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Reproduce the paper's tables on the public test split (offline, all three modes), replay one test "
        "sequence through the node graph in every mode (online check), print Table II and rewrite the README's "
        "results section. About 8 minutes on 2 cores."
    )
    parser.add_argument("--out", type=Path, default=evaluate.DEFAULT_OUT,
                        help=f"results folder (default {evaluate.DEFAULT_OUT})")
    parser.add_argument("--data-dir", type=Path, default=evaluate.DEFAULT_DATA_DIR,
                        help=f"where the test split is, generated when missing (default {evaluate.DEFAULT_DATA_DIR})")
    parser.add_argument("--online-rate", type=float, default=3.0,
                        help="replay speed of the online check (default 3: the whole demo stays under 10 minutes "
                        "on 2 cores; the graph keeps up at 5x)")
    parser.add_argument("--readme", type=Path, default=Path("README.md"),
                        help="README whose results block is rewritten (default README.md)")
    parser.add_argument("--no-readme", action="store_true", help="leave the README alone")


def online_sequence_name() -> str:
    """Folder name of the online-checked test sequence."""
    from gpr_sim.benchmark import load_benchmark
    from gpr_sim.sequence import sequence_name

    for entry in load_benchmark().select(split="test", site=ONLINE_SITE):
        if entry.seed == ONLINE_SEED:
            return sequence_name(entry.config())
    raise SystemExit(f"gpr-loc demo: the benchmark has no {ONLINE_SITE} test sequence of seed {ONLINE_SEED}")


def main(args: argparse.Namespace) -> int:
    parser = argparse.ArgumentParser(prog="gpr-loc evaluate")
    evaluate.add_arguments(parser)
    argv = ["--out", str(args.out), "--data-dir", str(args.data_dir), "--online",
            "--online-select", online_sequence_name(), "--online-rate", str(args.online_rate)]
    if not args.no_readme:
        argv += ["--readme", str(args.readme)]
    eval_args = parser.parse_args(argv)
    eval_args.readme_command = "make demo"
    return evaluate.main(eval_args)
