"""`gpr-loc calibrate WHAT`: measure figures that shipped defaults are set from, one subcommand per figure.

    gpr-loc calibrate scale-priors [--weights FILE] [--gate FILE] [--data PATH ...] [--data-dir DIR]

``scale-priors``: the two priors of the wheel-scale filter (`gpr_fusion.wheel_scale`), `FusionConfig`'s
``wheel_scale_prior_sigma`` and ``wheel_scale_gpr_bias_sigma`` (src/gpr_fusion/gpr_fusion/config.py, and
src/gpr_fusion/config/gpr_loc.yaml), measured on training data, never on the test split:

- ``wheel_scale_prior_sigma``, the spread of the wheel's own scale error over runs: the RMS over the sequences
  (default: the benchmark's training split) of the wheel's per-sequence scale bias over its labelled pairs
  (`gpr_training.odom.metrics`: the sum of its displacements over the sum of the total-station distances, less 1),
  which holds its radius error and its slips;
- ``wheel_scale_gpr_bias_sigma``, the spread of GPR's per-sequence scale bias: the RMS over GPR-OdomNet's
  validation sequences (its manifest's ``data.validation_sequences``: whole sequences its training never saw; they
  must be among the sequences) of its per-sequence bias on the pairs the HVS gate keeps. The model's per-site scale
  is calibrated on those sequences' pairs, which pulls each site's mean towards zero but leaves their spread; with
  two sequences per site the figure is rough. (Signs from the wheel, as the node's.)

With both equal, s settles halfway between the wheel and GPR (share sigma_s^2 / (sigma_s^2 + sigma_b^2) = 0.5).
Labels come from the four CSVs alone, so ``--data`` may name real CMU-GPR folders too. The last line printed is
the two figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

DEFAULT_DATA_DIR = Path("data/benchmark")


def shipped_from() -> str:
    """Where the shipped priors come from, with their values as `FusionConfig` holds them."""
    from gpr_fusion.config import FusionConfig

    d = FusionConfig()
    return (
        f"The shipped defaults ({d.wheel_scale_prior_sigma:g} and {d.wheel_scale_gpr_bias_sigma:g}) are this "
        "command's figures with the shipped weights on the benchmark's training split (`gpr-loc calibrate "
        "scale-priors`, no options), rounded to two decimals; a slow test "
        "(test/tools/gpr_loc/commands/test_calibrate.py) checks that they still round to them."
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = "Measure the figures that shipped defaults are set from; `gpr-loc calibrate WHAT --help`."
    sub = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
    p = sub.add_parser(
        "scale-priors",
        help="the wheel-scale filter's two priors (FusionConfig wheel_scale_prior_sigma, wheel_scale_gpr_bias_sigma)",
        description=(
            "Measure FusionConfig's wheel_scale_prior_sigma (RMS of the wheel's per-sequence scale bias over the "
            "sequences) and wheel_scale_gpr_bias_sigma (RMS of GPR-OdomNet's per-sequence scale bias on the "
            "HVS-gated pairs of its validation sequences), both as fractions. " + shipped_from()
        ),
    )
    p.add_argument("--weights", type=Path, default=None, metavar="FILE",
                   help="GPR-OdomNet weights; their manifest names the validation sequences (default: the shipped)")
    p.add_argument("--gate", type=Path, default=None, metavar="FILE",
                   help="HVS-Net weights of the gate (default: the shipped hvs)")
    p.add_argument("--data", type=Path, nargs="+", default=None, metavar="PATH",
                   help="CMU-GPR sequence folders, or folders holding them (default: the benchmark's training split)")
    p.add_argument("--data-dir", type=Path, default=DEFAULT_DATA_DIR, metavar="DIR",
                   help=f"where the benchmark's sequences are, generated when missing (default {DEFAULT_DATA_DIR})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=main_scale_priors)


def main(args: argparse.Namespace) -> int:
    run: Callable[[argparse.Namespace], int] = args.run
    return run(args)


# --- scale-priors ------------------------------------------------------------------------------------------


def scale_bias_pct(est_m, true_m, mask) -> float:  # noqa: ANN001 - arrays (N,)
    """One sequence's scale bias [%] over the pairs ``mask`` (N,): sum of sign(true) * est over sum |true|, less 1
    (`gpr_training.odom.metrics`); NaN when the mask keeps no distance."""
    import numpy as np

    from gpr_training.odom.metrics import displacement_metrics

    names = np.full(np.asarray(true_m).size, "run", dtype=object)
    return 100.0 * displacement_metrics(est_m, true_m, names, mask=mask).bias_by_sequence.get("run", float("nan"))


def share(prior_sigma: float, gpr_bias_sigma: float) -> float:
    """How far s moves towards agreeing GPR speeds: sigma_s^2 / (sigma_s^2 + sigma_b^2) (NaN when both are 0)."""
    total = prior_sigma**2 + gpr_bias_sigma**2
    return prior_sigma**2 / total if total > 0 else float("nan")


def rms(values: list[float]) -> float:
    """Root mean square of the finite values; NaN when there is none."""
    finite = [v for v in values if v == v and abs(v) != float("inf")]
    return (sum(v * v for v in finite) / len(finite)) ** 0.5 if finite else float("nan")


def _folders(args: argparse.Namespace) -> list[Path]:
    from gpr_sim.benchmark import ensure_folders, load_benchmark
    from gpr_training.odom.dataset import find_sequence_folders

    if args.data:
        return find_sequence_folders(args.data)
    return ensure_folders(load_benchmark().select(split="train"), args.data_dir,
                          say=lambda line: print(line, file=sys.stderr))


def main_scale_priors(args: argparse.Namespace) -> int:
    import numpy as np

    from gpr_fusion.config import FusionConfig
    from gpr_odom.inference import OdomEstimator
    from gpr_odom.velocity import direction_from_displacement
    from gpr_odom.weights import load_weights
    from gpr_saliency.inference import SaliencyGate
    from gpr_training.errors import DatasetError
    from gpr_training.odom.dataset import load_pairs

    folders = _folders(args)
    loaded = load_weights(args.weights)
    val_names = set(loaded.manifest.get("data", {}).get("validation_sequences") or [])
    if not val_names:
        raise DatasetError(f"{loaded.path}: its manifest names no validation sequences (data.validation_sequences)")
    missing = sorted(val_names - {f.name for f in folders})
    if missing:
        raise DatasetError(f"{missing[0]}: a validation sequence of the GPR-OdomNet weights {loaded.path} is not "
                           f"among the {len(folders)} folders ({len(missing)} missing)")
    gate = SaliencyGate.from_file(args.gate, variant="hvs")

    wheel: dict[str, list[float]] = {}
    gpr: dict[str, list[float]] = {}
    print(f"{'sequence':40s} {'wheel':>7s} {'GPR kept':>9s} {'wheel kept':>11s} {'kept':>5s}   [scale bias %]")
    for sp in load_pairs(folders, progress=not args.no_progress):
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
            row += f" {g:+9.2f} {w_kept:+11.2f} {kept.sum() / max(int(v.sum()), 1):5.2f}"
        print(row)
    print(f"\n{'site':8s} {'wheel RMS':>10s} {'(n)':>4s} {'GPR kept RMS':>13s} {'(n)':>4s}   [%]")
    for site in sorted(wheel):
        print(f"{site:8s} {rms(wheel[site]):10.2f} {len(wheel[site]):4d} {rms(gpr.get(site, [])):13.2f} "
              f"{len(gpr.get(site, [])):4d}")
    all_w = [x for v in wheel.values() for x in v]
    all_g = [x for v in gpr.values() for x in v]
    sw, sg = rms(all_w) / 100.0, rms(all_g) / 100.0
    print(f"{'overall':8s} {100 * sw:10.2f} {len(all_w):4d} {100 * sg:13.2f} {len(all_g):4d}")
    d = FusionConfig()
    print(f"\nmeasured: wheel_scale_prior_sigma {sw:.3f}, wheel_scale_gpr_bias_sigma {sg:.3f}; s moves "
          f"{share(sw, sg):.2f} of the way to GPR")
    ds, db = d.wheel_scale_prior_sigma, d.wheel_scale_gpr_bias_sigma
    print(f"defaults: wheel_scale_prior_sigma {ds:g}, wheel_scale_gpr_bias_sigma {db:g}; share {share(ds, db):.2f}")
    print(json.dumps({"wheel_scale_prior_sigma": round(sw, 4), "wheel_scale_gpr_bias_sigma": round(sg, 4)}))
    return 0
