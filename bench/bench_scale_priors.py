"""Analysis: the two priors of the wheel-scale filter, measured on training data (never on the test split).

Run (from the repository root): ``python bench/bench_scale_priors.py [--weights FILE] [--gate FILE]``

`gpr_fusion.wheel_scale` calibrates the wheel's speed scale s against GPR speeds that share one scale
error b per run. How far it moves s is set by two priors (`FusionConfig`):

- ``wheel_scale_prior_sigma``: the spread of the wheel's own scale error over runs. Measured here as
  the RMS over every training-split sequence of the wheel's per-sequence scale bias over its labelled
  pairs (`gpr_training.odom.metrics`: the sum of its displacements over the sum of the total-station distances,
  less 1), which holds its radius error and its slips.
- ``wheel_scale_gpr_bias_sigma``: the spread of GPR's per-sequence scale bias. Measured as the RMS
  over GPR-OdomNet's validation sequences (its manifest's ``validation_sequences``: whole sequences its
  training never saw) of its per-sequence bias on the pairs the HVS gate keeps. The model's per-site
  scale is calibrated on those sequences' pairs, which pulls each site's mean towards zero but leaves
  their spread; with two sequences per site the figure is rough. (Signs from the wheel, as the node's.)

With both equal, s settles halfway between the wheel and GPR (share sigma_s^2 / (sigma_s^2 + sigma_b^2)
= 0.5): the mean of two independent scale errors of equal spread has 1/sqrt(2) of it.
Labels come from the four CSVs alone (`gpr_training.odom.dataset`), so this runs on real CMU-GPR folders too
(``--data``: the folders whose wheel bias to measure).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def scale_bias_pct(est_m: np.ndarray, true_m: np.ndarray, mask: np.ndarray) -> float:
    """One sequence's scale bias [%] over the pairs ``mask`` (N,) (`gpr_training.odom.metrics`)."""
    from gpr_training.odom.metrics import displacement_metrics

    names = np.full(true_m.size, "run", dtype=object)
    return 100.0 * displacement_metrics(est_m, true_m, names, mask=mask).bias_by_sequence["run"]


def share(prior_sigma: float, gpr_bias_sigma: float) -> float:
    """How far s moves towards agreeing GPR speeds: sigma_s^2 / (sigma_s^2 + sigma_b^2)."""
    return prior_sigma**2 / (prior_sigma**2 + gpr_bias_sigma**2)


def _rms(x: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x else float("nan")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--weights", type=Path, default=None, help="GPR-OdomNet weights (default: the shipped ones)")
    p.add_argument("--gate", type=Path, default=None, help="HVS-Net weights (default: the shipped hvs)")
    p.add_argument("--data-dir", type=Path, default=Path("data/benchmark"), help="benchmark sequences")
    p.add_argument("--data", type=Path, nargs="+", default=None, metavar="PATH",
                   help="sequence folders for the wheel's figure (default: the benchmark's training split)")
    args = p.parse_args(argv)

    from gpr_fusion.config import FusionConfig
    from gpr_odom.inference import OdomEstimator
    from gpr_odom.velocity import direction_from_displacement
    from gpr_odom.weights import load_weights
    from gpr_saliency.inference import SaliencyGate
    from gpr_sim.benchmark import load_benchmark
    from gpr_sim.sequence import sequence_name, simulate_to
    from gpr_training.odom.dataset import find_sequence_folders, load_pairs

    if args.data:
        folders = find_sequence_folders(args.data)
    else:
        folders = []
        for entry in load_benchmark().select(split="train"):
            folder = args.data_dir / sequence_name(entry.config())
            folders.append(folder if folder.is_dir() else simulate_to(args.data_dir, entry.config()))
    manifest = load_weights(args.weights).manifest
    val_names = set(manifest.get("data", {}).get("validation_sequences") or [])
    missing = sorted(val_names - {f.name for f in folders})
    if missing:
        sys.exit(f"{missing[0]}: a validation sequence of the GPR-OdomNet weights is not among the folders")
    gate = SaliencyGate.from_file(args.gate, variant="hvs")

    wheel: dict[str, list[float]] = {}
    gpr: dict[str, list[float]] = {}
    print(f"{'sequence':40s} {'wheel':>7s} {'GPR kept':>9s} {'wheel kept':>11s} {'kept':>5s}   [scale bias %]")
    for sp in load_pairs(folders, progress=True):
        v = sp.labels.valid
        w = scale_bias_pct(sp.labels.wheel_m, sp.labels.dist_m, v)
        wheel.setdefault(sp.site, []).append(w)
        row = f"{sp.name:40s} {w:+7.2f}"
        if sp.name in val_names:
            prev = sp.windows[sp.prev_idx].astype(np.float32)
            curr = sp.windows[sp.curr_idx].astype(np.float32)
            dist, _ = OdomEstimator.from_file(args.weights, site=sp.site, num_threads=1).estimate_batch(prev, curr)
            est = direction_from_displacement(np.nan_to_num(sp.labels.wheel_m)) * dist
            kept = v & (gate.scores(prev, curr) >= gate.threshold)
            g = scale_bias_pct(est, sp.labels.dist_m, kept)
            gpr.setdefault(sp.site, []).append(g)
            w_kept = scale_bias_pct(sp.labels.wheel_m, sp.labels.dist_m, kept)
            row += f" {g:+9.2f} {w_kept:+11.2f} {kept.sum() / v.sum():5.2f}"
        print(row)
    print(f"\n{'site':8s} {'wheel RMS':>10s} {'(n)':>4s} {'GPR kept RMS':>13s} {'(n)':>4s}   [%]")
    for site in sorted(wheel):
        print(f"{site:8s} {_rms(wheel[site]):10.2f} {len(wheel[site]):4d} {_rms(gpr.get(site, [])):13.2f} "
              f"{len(gpr.get(site, [])):4d}")
    all_w = [x for v in wheel.values() for x in v]
    all_g = [x for v in gpr.values() for x in v]
    sw, sg = _rms(all_w) / 100.0, _rms(all_g) / 100.0
    print(f"{'overall':8s} {100 * sw:10.2f} {len(all_w):4d} {100 * sg:13.2f} {len(all_g):4d}")
    d = FusionConfig()
    print(f"\nmeasured: wheel_scale_prior_sigma {sw:.3f}, wheel_scale_gpr_bias_sigma {sg:.3f}; s moves "
          f"{share(sw, sg):.2f} of the way to GPR")
    ds, db = d.wheel_scale_prior_sigma, d.wheel_scale_gpr_bias_sigma
    print(f"defaults: wheel_scale_prior_sigma {ds:g}, wheel_scale_gpr_bias_sigma {db:g}; share {share(ds, db):.2f}")
    print(json.dumps({"wheel_scale_prior_sigma": round(sw, 4), "wheel_scale_gpr_bias_sigma": round(sg, 4)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
