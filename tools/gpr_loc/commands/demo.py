"""`gpr-loc demo`: the main job of `make demo`.

Until the evaluation lands it is the node graph on one short generated sequence: simulate it
(CMU-GPR CSVs), convert it to a bag, replay the bag through `gpr-loc launch` with a recorder
attached, then print what each stage published and the ATE of /odometry against the total
station.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bag_convert.convert import convert_sequence, default_bag_path
from bag_convert.replay import bag_topics, open_bag
from bag_convert.tum import topic_poses
from gpr_loc.online import run_online
from gpr_sim import SimConfig, sequence_name, simulate_to

STAGES = ("/gpr/bscan_pair", "/gpr/saliency", "/gpr/velocity", "/odometry", "/ground_truth/position")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("results/demo"), help="work folder (default results/demo)")
    parser.add_argument("--site", default="nsh_h", choices=("gates_g", "nsh_b", "nsh_h"))
    parser.add_argument("--seed", type=int, default=901, help="generator seed (default: a test seed)")
    parser.add_argument("--duration", type=float, default=60.0, metavar="S", help="sequence length (default 60 s)")
    parser.add_argument("--rate", type=float, default=2.0, help="replay speed (default 2x)")


def position_ate_m(est_t_ns: np.ndarray, est_p: np.ndarray, gt_t_ns: np.ndarray, gt_p: np.ndarray) -> float:
    """RMSE of position after a rigid (SE(3), no scale) Umeyama alignment, ground truth matched by time."""
    from evo.core.geometry import umeyama_alignment

    inside = (gt_t_ns >= est_t_ns[0]) & (gt_t_ns <= est_t_ns[-1])
    gt_t, gt = gt_t_ns[inside], gt_p[inside]
    est = np.stack([np.interp(gt_t, est_t_ns, est_p[:, i]) for i in range(3)], axis=1)
    rot, trans, _ = umeyama_alignment(est.T, gt.T, with_scale=False)
    aligned = (rot @ est.T).T + trans
    return float(np.sqrt(np.mean(np.sum((aligned - gt) ** 2, axis=1))))


def main(args: argparse.Namespace) -> int:
    data = args.out / "data"
    seq_dir = data / sequence_name(SimConfig(site=args.site, seed=args.seed, duration_s=args.duration))
    if not seq_dir.is_dir():
        print(f"simulating {args.duration:g} s of {args.site} (seed {args.seed}) ...")
        seq_dir = simulate_to(data, SimConfig(site=args.site, seed=args.seed, duration_s=args.duration),
                              progress=True)
    bag = default_bag_path(seq_dir)
    if not bag.exists():
        print("\n".join(convert_sequence(seq_dir, bag).lines()))
    print(f"replaying {bag.name} at {args.rate:g}x through the node graph ...")
    run = run_online(bag, args.out / "online", rate=args.rate)
    reader = open_bag(run.record_bag)
    counts = {t.name: t.count for t in bag_topics(reader)}
    reader.close()
    print("\npublished during the replay:")
    for topic in STAGES:
        print(f"  {topic:<24} {counts.get(topic, 0):>7}")
    if counts.get("/odometry") and counts.get("/ground_truth/position"):
        est = topic_poses(run.record_bag, "/odometry")
        gt = topic_poses(run.record_bag, "/ground_truth/position")
        ate_m = position_ate_m(est[0], est[1], gt[0], gt[1])
        print(f"\nATE of /odometry vs the total station (SE(3)-aligned): {ate_m:.3f} m")
    print(f"\nrecorded bag: {run.record_bag}\nnode logs:    {run.log_dir}")
    return 0
