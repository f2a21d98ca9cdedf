"""`gpr-loc plot-bscan`: a sequence's whole-track B-scan as a PNG."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bag_convert.csv_io import drop_summary, read_sequence
from gpr_sim.bscan_plot import plot_bscan


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Render a sequence's B-scan (dewowed, background removed, SEC gain of the site) over the whole "
        "track, with trace index and metres travelled on the axes, and below it the richest stretch "
        "at full resolution."
    )
    parser.add_argument("sequence", type=Path, metavar="SEQUENCE_DIR", help="the sequence folder")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="PNG", help="picture to write")
    parser.add_argument("--distance", choices=("auto", "ts", "wheel"), default="auto",
                        help="source of the metres axis (default: total station if it covers the run)")
    parser.add_argument("--excerpt-traces", type=int, default=400,
                        help="traces in the full-resolution excerpt (0: none; default 400)")
    parser.add_argument("--dpi", type=int, default=120,
                        help="resolution of the 16 x 8 inch figure (default 120)")
    parser.add_argument("--skip-bad", action="store_true", help="drop invalid CSV rows instead of failing")


def main(args: argparse.Namespace) -> int:
    seq = read_sequence(args.sequence, skip_bad=args.skip_bad)
    if seq.dropped:
        print(f"{args.sequence}: {drop_summary(seq.dropped)}", file=sys.stderr)
    png = plot_bscan(seq, args.output, distance_source=args.distance, excerpt_traces=args.excerpt_traces,
                     dpi=args.dpi)
    print(png)
    return 0
