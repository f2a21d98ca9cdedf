"""`gpr-loc`: the one command-line entry point, with a subcommand per job.

Each subcommand lives in `gpr_loc.commands.<name>` with `add_arguments(parser)` and
`main(args) -> int`. Only the chosen subcommand's module is imported, so `gpr-loc --help`
stays fast and needs neither torch nor rclpy. A `GprLocError` is printed as one line, exit 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from gpr_common.errors import GprLocError

#: name -> one-line help. The module is gpr_loc.commands.<name with '-' as '_'>.
COMMANDS: dict[str, str] = {
    "simulate": "write a synthetic CMU-GPR sequence (four CSVs + truth sidecar)",
    "site-stats": "print per-site statistics of sequences (feature-sparse windows, rebar period)",
    "plot-bscan": "render a sequence's whole-track B-scan to PNG",
    "bag-convert": "convert a CMU-GPR sequence folder to a rosbag2 bag",
    "replay": "play a bag into the node graph, with /clock",
    "record": "record topics of a running graph to a bag and TUM trajectory files",
    "launch": "start the node graph, one process per node",
    "train": "train GPR-OdomNet or HVS-Net on the public training split",
    "evaluate": "reproduce the paper's tables on the public test split or given sequences",
    "bench": "measure speed: real-time factors, latency, update times",
    "calibrate": "measure the figures shipped defaults are set from (scale-priors)",
    "demo": "the main job of `make demo`",
}

EXIT_NOT_BUILT = 3


def _module_name(command: str) -> str:
    return "gpr_loc.commands." + command.replace("-", "_")


def _top_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gpr-loc",
        description="GPR + IMU + wheel-encoder localization for ground robots (ROS 2 Jazzy).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="commands:\n"
        + "\n".join(f"  {name:<12} {text}" for name, text in COMMANDS.items())
        + "\n\n`gpr-loc COMMAND --help` describes one command.",
    )
    parser.add_argument("command", nargs="?", choices=list(COMMANDS), metavar="COMMAND")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    if not argv or argv[0] not in COMMANDS:
        top.parse_args(argv)  # -h exits 0, an unknown command exits 2, both with argparse's message
        top.print_help()
        return 0
    command, rest = argv[0], argv[1:]
    try:
        module = importlib.import_module(_module_name(command))
    except ModuleNotFoundError as exc:
        if exc.name != _module_name(command):
            raise
        print(f"gpr-loc {command}: not built yet ({COMMANDS[command]})", file=sys.stderr)
        return EXIT_NOT_BUILT
    parser = argparse.ArgumentParser(prog=f"gpr-loc {command}", description=COMMANDS[command])
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.main(args) or 0)
    except GprLocError as exc:
        print(f"gpr-loc {command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"gpr-loc {command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
