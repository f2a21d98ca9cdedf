"""`gpr-loc bag-convert`: a CMU-GPR sequence folder (generated or real) to a rosbag2 bag."""

from __future__ import annotations

import argparse
from pathlib import Path

from bag_convert.convert import convert_sequence


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Convert a CMU-GPR sequence folder (<time_s>-<time_ns>-<site>-cmu-gpr with gpr_meas.csv, "
        "imu_meas.csv, we_odom.csv, ts_meas.csv) to a rosbag2 bag with /gpr/trace, /imu/data, "
        "/wheel/odometry and /ground_truth/position, stamped from the CSV time column."
    )
    parser.add_argument("sequence", type=Path, metavar="SEQUENCE_DIR", help="the sequence folder")
    parser.add_argument("-o", "--out", type=Path, default=None, metavar="BAG",
                        help="output bag folder (default: SEQUENCE_DIR_bag beside the folder)")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage (default mcap)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing bag")
    parser.add_argument("--skip-bad", action="store_true",
                        help="drop invalid CSV rows (and list them) instead of failing on the first")
    parser.add_argument("--imu-orientation", action="store_true",
                        help="fill Imu.orientation from the CSV's quaternion columns (default: marked not provided)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    summary = convert_sequence(args.sequence, args.out, storage=args.storage, overwrite=args.overwrite,
                               skip_bad=args.skip_bad, use_imu_orientation=args.imu_orientation,
                               progress=not args.no_progress)
    print("\n".join(summary.lines()))
    return 0
