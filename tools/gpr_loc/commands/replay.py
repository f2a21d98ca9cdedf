"""`gpr-loc replay`: play a bag into the node graph with its stamps and /clock."""

from __future__ import annotations

import argparse
from pathlib import Path

from gpr_common.errors import ConfigError


def _wait_spec(text: str) -> tuple[str, int]:
    topic, _, count = text.partition(":")
    try:
        return topic, int(count or 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected TOPIC or TOPIC:COUNT") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Publish every message of a rosbag2 bag with its stored type and stamp, keeping the bag's "
        "timing scaled by --rate, and /clock (start the graph with --use-sim-time). Prints the "
        "published count per topic and exits 0 when done."
    )
    parser.add_argument("bag", type=Path, metavar="BAG")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    parser.add_argument("--start", type=float, default=0.0, metavar="S", help="skip the first S seconds")
    parser.add_argument("--loop", action="store_true", help="start over at the end (the clock jumps back)")
    parser.add_argument("--wait-for", type=_wait_spec, nargs="+", default=[], metavar="TOPIC[:N]",
                        help="before the first message, wait until TOPIC has N subscribers (default N=1)")
    parser.add_argument("--wait-timeout", type=float, default=30.0, metavar="S",
                        help="give up waiting for subscribers after S seconds (exit 2)")


def _check_wait_topics(bag: Path, topics: list[str]) -> None:
    """Before any ROS set-up: a --wait-for topic the bag lacks is an error that names the bag."""
    if not topics:
        return
    from bag_convert.errors import DataError
    from bag_convert.replay import bag_topics, open_bag

    reader = open_bag(bag)
    try:
        have = [t.name for t in bag_topics(reader)]
    finally:
        reader.close()
    missing = [t for t in topics if t not in have]
    if missing:
        raise DataError(f"{bag}: no {', '.join(missing)} in the bag to --wait-for "
                        f"(it has {', '.join(have) or 'no topics'})")


def main(args: argparse.Namespace) -> int:
    from bag_convert.ros.replayer import ReplayOptions, replay

    if args.rate <= 0:
        raise ConfigError(f"--rate {args.rate}: must be positive")
    _check_wait_topics(args.bag, [topic for topic, _ in args.wait_for])
    counts = replay(args.bag, ReplayOptions(rate=args.rate, start_s=args.start, loop=args.loop,
                                            wait_for=tuple(args.wait_for), wait_timeout_s=args.wait_timeout))
    for topic, n in sorted(counts.items()):
        print(f"published {n:>8} {topic}")
    return 0
