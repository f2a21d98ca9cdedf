"""`gpr-loc bench`: how fast the offline pipeline and the online graph are.

    gpr-loc bench [SEQUENCE_DIR ...] [--jobs 2] [--rates 1 5] [--no-online] [--out results/bench]

Offline: the real-time factor of the pipeline per stage and in total (``--jobs`` worker
processes) over the given folders, by default the first test sequence of every site. Online: a
short generated sequence (``--site``, ``--seed``, ``--duration``) replayed through the launched
graph in intermittent mode at each of ``--rates``: /odometry latency p50/p99 from the arrival of
the triggering IMU message, dropped messages per topic, CPU per node. Targets (issue 9):
offline >= 20x real time on 2 cores; online keeps up at 5x with no IMU or GPR message dropped
and p99 latency < 20 ms. Writes OUT/bench.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

DEFAULT_OUT = Path("results/bench")
TARGET_OFFLINE_RTF = 20.0
TARGET_P99_MS = 20.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Measure the speed of gpr-loc: the offline pipeline's real-time factor per stage and in total, and the "
        "online node graph at each replay rate (/odometry latency from the triggering IMU message's arrival, "
        "dropped messages per topic, CPU per node). Writes OUT/bench.json."
    )
    parser.add_argument("sequences", nargs="*", type=Path, metavar="SEQUENCE_DIR",
                        help="folders for the offline figures (default: the first test sequence of every site)")
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"), metavar="DIR",
                        help="where the benchmark's sequences are, generated when missing (default data/benchmark)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                        help=f"work folder (default {DEFAULT_OUT})")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="offline worker processes (default 2)")
    parser.add_argument("--no-offline", action="store_true", help="skip the offline figures")
    parser.add_argument("--no-online", action="store_true", help="skip the online graph")
    parser.add_argument("--rates", type=float, nargs="+", default=[1.0, 5.0], help="replay rates (default 1 5)")
    parser.add_argument("--site", default="nsh_h", choices=("gates_g", "nsh_b", "nsh_h"), help="online sequence's site")
    parser.add_argument("--seed", type=int, default=901, help="online sequence's seed (default 901, a test seed)")
    parser.add_argument("--duration", type=float, default=60.0, metavar="S",
                        help="online sequence's length (default 60 s)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def _default_folders(args: argparse.Namespace) -> list[Path]:
    from gpr_sim.benchmark import ensure_folders, load_benchmark

    firsts: dict = {}
    for entry in load_benchmark().select(split="test"):
        firsts.setdefault(entry.site, entry)
    return ensure_folders(list(firsts.values()), args.data_dir)


def _offline(args: argparse.Namespace) -> dict:
    from gpr_eval.bench import offline_benchmark
    from gpr_eval.pipeline import ModelPaths, PipelineConfig
    from gpr_training.odom.dataset import find_sequence_folders

    folders = find_sequence_folders(args.sequences) if args.sequences else _default_folders(args)
    res = offline_benchmark(folders, PipelineConfig(), ModelPaths(), jobs=args.jobs, progress=not args.no_progress)
    print(f"offline pipeline: {res['data_s']:.0f} s of data ({len(folders)} sequences) in {res['wall_s']:.1f} s with "
          f"{res['jobs']} worker(s): {res['real_time_factor']:.1f}x real time (target >= {TARGET_OFFLINE_RTF:g}x)")
    if res["real_time_factor_per_core"]:
        print(f"  CPU in the workers: {res['cpu_s']:.1f} s, {res['real_time_factor_per_core']:.1f}x real time per core")
    if res["skipped_modes"]:
        print(f"  (modes skipped for missing weights: {', '.join(res['skipped_modes'])})")
    print(f"  {'stage':<20} {'seconds':>8} {'x real time':>12}")
    for stage, s in res["stage_s"].items():
        print(f"  {stage:<20} {s:>8.2f} {res['stage_real_time_factor'][stage]:>12.1f}")
    print(f"  {'all, one process':<20} {res['sequential_s']:>8.2f} {res['data_s'] / res['sequential_s']:>12.1f}")
    return res


def _online(args: argparse.Namespace) -> list[dict]:
    from bag_convert.convert import convert_sequence, default_bag_path
    from gpr_eval.bench import online_benchmark
    from gpr_eval.online_check import write_graph_params
    from gpr_eval.pipeline import ModelPaths, PipelineConfig
    from gpr_sim import SimConfig, sequence_name, simulate_to

    data = args.out / "data"
    cfg = SimConfig(site=args.site, seed=args.seed, duration_s=args.duration)
    folder = data / sequence_name(cfg)
    if not folder.is_dir():
        folder = simulate_to(data, cfg)
    bag = default_bag_path(folder)
    if not (bag / "metadata.yaml").is_file():
        convert_sequence(folder, bag, overwrite=bag.exists(), progress=False)
    paths = ModelPaths()
    have_odom, gates = paths.available()
    mode = "intermittent" if have_odom and "hvs" in gates else "imu_we"
    params = write_graph_params(args.out / f"params_{mode}.yaml", PipelineConfig(), args.site, mode, paths)
    out = []
    for rate in args.rates:
        print(f"online graph ({mode}) at {rate:g}x on {args.duration:g} s of {args.site} ...", flush=True)
        res = online_benchmark(bag, params, args.out / f"online_{rate:g}x", rate=rate, duration_s=args.duration)
        res["mode"] = mode
        p50, p99 = res["latency_p50_ms"], res["latency_p99_ms"]
        lat = "n/a" if p50 is None else f"p50 {p50:.1f} ms, p99 {p99:.1f} ms, max {res['latency_max_ms']:.1f} ms"
        print(f"  /odometry latency from the IMU message's arrival: {lat} ({res['latency_matched']} matched; "
              f"target p99 < {TARGET_P99_MS:g} ms)")
        for link, d in res["delivery"].items():
            print(f"  {link:<34} sent {d['sent']:>7} received {d['received']:>7} dropped {d['dropped']:>5}")
        for node, pct in sorted(res["cpu_percent"].items()):
            print(f"  CPU {node:<14} {pct:6.1f} % of a core")
        out.append(res)
    return out


def main(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    doc: dict = {"targets": {"offline_real_time_factor": TARGET_OFFLINE_RTF, "online_p99_ms": TARGET_P99_MS}}
    if not args.no_offline:
        doc["offline"] = _offline(args)
    if not args.no_online:
        doc["online"] = _online(args)
    path = args.out / "bench.json"
    path.write_text(json.dumps(doc, indent=2, default=float) + "\n")
    print(f"wrote {path}", file=sys.stderr)
    return 0
