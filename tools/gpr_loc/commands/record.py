"""`gpr-loc record`: topics of a running graph to a bag, plus TUM trajectory files."""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_TOPICS = ["/odometry", "/ground_truth/position", "/gpr/velocity", "/gpr/saliency", "/diagnostics"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Record topics of a running graph to a rosbag2 bag until Ctrl-C (or --duration), then export "
        "/odometry and /ground_truth/position as TUM trajectory files (stamp x y z qx qy qz qw) for evo."
    )
    parser.add_argument("-o", "--out", type=Path, required=True, metavar="BAG", help="bag folder to create")
    parser.add_argument("topics", nargs="*", default=DEFAULT_TOPICS, metavar="TOPIC",
                        help=f"topics to record (default: {' '.join(DEFAULT_TOPICS)})")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    parser.add_argument("--use-sim-time", action="store_true", help="stamp bag entries with /clock time")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    parser.add_argument("--tum-dir", type=Path, default=None, metavar="DIR",
                        help="where the TUM files go (default: the bag folder)")
    parser.add_argument("--ready-file", type=Path, default=None, help=argparse.SUPPRESS)


def main(args: argparse.Namespace) -> int:
    from bag_convert.ros.recorder import record
    from bag_convert.tum import topic_poses, write_tum

    counts = record(args.out, list(args.topics), duration_s=args.duration, use_sim_time=args.use_sim_time,
                    storage=args.storage, ready_file=args.ready_file)
    for topic in args.topics:
        print(f"recorded {counts.get(topic, 0):>8} {topic}")
    tum_dir = args.tum_dir or args.out
    for topic, name in (("/odometry", "odometry.tum"), ("/ground_truth/position", "ground_truth.tum")):
        if counts.get(topic):
            path = write_tum(tum_dir / name, *topic_poses(args.out, topic))
            print(f"wrote {path}")
    return 0
