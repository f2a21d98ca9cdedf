"""`gpr-loc site-stats`: how feature-sparse and how periodic each sequence's radar data is."""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from bag_convert.csv_io import drop_summary, read_sequence
from gpr_sim.site_stats import SPARSE_ECHO_FRACTION, sequence_stats, site_summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Per sequence and per site: the fraction of feature-sparse windows (windows in which fewer than "
        f"{SPARSE_ECHO_FRACTION:.0%} of the samples stand 4 sigma out of the noise) and the along-track "
        "autocorrelation peak (its period in metres: the rebar spacing where there is rebar). Computed "
        "from the four CSV files only (radar, and wheel or total-station distance), so it works on real "
        "CMU-GPR folders too."
    )
    parser.add_argument("sequences", nargs="+", type=Path, metavar="SEQUENCE_DIR", help="sequence folders")
    parser.add_argument("--window-m", type=float, default=1.0,
                        help="window length along the track (m, default 1)")
    parser.add_argument("--distance", choices=("auto", "ts", "wheel"), default="auto",
                        help="distance source (default: the total station if it covers the run, "
                        "else the wheel)")
    parser.add_argument("--skip-bad", action="store_true", help="drop invalid CSV rows instead of failing")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH",
                        help="also write the numbers as JSON")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _f(value: float, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def main(args: argparse.Namespace) -> int:
    stats = []
    items = tqdm(args.sequences, desc="site-stats", unit="seq", disable=args.no_progress, file=sys.stderr)
    for folder in items:
        seq = read_sequence(folder, skip_bad=args.skip_bad)
        if seq.dropped:
            print(f"{folder}: {drop_summary(seq.dropped)}", file=sys.stderr)
        stats.append(sequence_stats(seq, window_m=args.window_m, source=args.distance))

    head = f"{'sequence':<40} {'site':<8} {'traces':>6} {'length_m':>8} {'dist':>5} {'noise':>6} " \
           f"{'windows':>7} {'sparse':>6} {'echo':>6} {'period_m':>8} {'acf_pk':>6}"
    print(head)
    for s in stats:
        print(f"{s.name:<40} {s.site:<8} {s.n_traces:>6d} {s.length_m:>8.1f} {s.distance_source:>5} "
              f"{s.noise_counts:>6.1f} {s.n_windows:>7d} {_f(s.sparse_fraction, '6.3f'):>6} "
              f"{_f(s.median_echo_fraction, '6.3f'):>6} {_f(s.acf_period_m, '8.3f'):>8} {s.acf_peak:>6.2f}")
    summary = site_summary(stats)
    print()
    print(f"{'site':<8} {'sequences':>9} {'length_m':>8} {'windows':>7} {'sparse':>6} "
          f"{'period_m':>8} {'acf_pk':>6}")
    for site, v in summary.items():
        print(f"{site:<8} {int(v['sequences']):>9d} {v['length_m']:>8.1f} {int(v['windows']):>7d} "
              f"{_f(v['sparse_fraction'], '6.3f'):>6} {_f(v['acf_period_m'], '8.3f'):>8} "
              f"{v['acf_peak']:>6.2f}")
    if args.json is not None:
        doc = {"sequences": [asdict(s) for s in stats], "sites": summary}
        args.json.write_text(json.dumps(doc, indent=2, allow_nan=True) + "\n", encoding="utf-8")
    return 0
