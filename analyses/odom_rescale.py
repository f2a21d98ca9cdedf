"""Analysis: GPR-OdomNet weights with each site's scale set again on their own validation sequences.

Run (from the repository root):

    python analyses/odom_rescale.py --min-m 0.05 --out /tmp/odom_moving.pt [--weights FILE] [--gated] [--stretch]

Training ends by setting each site's scale so that the estimates of its validation pairs add up to their
true distance (`gpr_training.odom.train.calibrate`). This script redoes that step on trained weights
(default: the shipped ones), over the validation pairs whose true distance is at least ``--min-m``
(`TrainConfig.calibrate_min_m`; 0 gives back the weights' own scale), and refits the variance model the
same way. With ``--gated`` the scale is set on the validation pairs the HVS gate keeps (``--saliency-weights-dir``,
default the shipped gate), the pairs intermittent fusion uses, and the variance model still on all of them. With
``--stretch`` each site's estimates are then stretched (`gpr_odom.velocity.ReadingStretch`, the manifest's
``reading_stretch``) by the inverse of their slope on the truth over the gate-kept moving pairs, about those pairs'
mean estimate (so the scale is kept), and the variance model is fitted to the stretched estimates. The
validation sequences are the ones the weights' manifest names (``data.validation_sequences``,
whole training sequences the network never saw), read from ``--data-dir``. It prints per site the standing
pairs' share and mean reading, the moving pairs' scale bias before and after, and the factor the scale moves
by (with ``--stretch``, the slope and pivot), and writes ``--out`` with its manifest.
The weights are then evaluated like any other (``gpr-loc evaluate --odom-weights OUT``). Analysis only:
the shipped weights come from ``gpr-loc train odom``, and their stretch from ``gpr-loc train stretch``, which
fits it on the same pairs the same way (`gpr_training.odom.stretch`) without setting the scale again.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

STANDING_M = 0.01  # pairs below this true distance count as standing (as in the reading diagnostics)
MOVING_M = 0.05  # and from this one on as moving


def _bias_pct(est_m: np.ndarray, true_m: np.ndarray) -> float:
    """Scale bias [%] of estimates (N,) against true distances (N,): sum estimated / sum true - 1."""
    return 100.0 * (float(est_m.sum()) / float(true_m.sum()) - 1.0)


def main(argv: list[str] | None = None) -> int:
    import torch

    from gpr_odom.weights import load_weights, save_weights
    from gpr_training.odom.config import TrainConfig
    from gpr_training.odom.stretch import fit_site_stretches, held_out_set
    from gpr_training.odom.train import calibrate, predict

    parser = argparse.ArgumentParser(prog="python analyses/odom_rescale.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--weights", type=Path, default=None, metavar="FILE",
                        help="GPR-OdomNet weights (default: the shipped)")
    parser.add_argument("--min-m", type=float, default=TrainConfig().calibrate_min_m, metavar="M",
                        help="calibrate on the validation pairs whose true distance is at least this [m] (default "
                             "%(default)g: every pair, as training does)")
    parser.add_argument("--gated", action="store_true",
                        help="set the scale on the validation pairs the HVS gate keeps only (default: on all)")
    parser.add_argument("--stretch", action="store_true",
                        help="stretch each site's estimates to slope 1 on the gate-kept moving pairs (default: no)")
    parser.add_argument("--saliency-weights-dir", type=Path, default=None, metavar="DIR",
                        help="--gated: folder of HVS-Net weights hvs.pt for the gate (default: the shipped)")
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"), metavar="DIR",
                        help="where the validation sequences are (default data/benchmark)")
    parser.add_argument("--out", type=Path, required=True, metavar="FILE",
                        help="the rescaled weights (.pt; a .json beside it)")
    parser.add_argument("--threads", type=int, default=2, metavar="N", help="preprocessing processes (default 2)")
    args = parser.parse_args(argv)

    loaded = load_weights(args.weights)
    model, manifest = loaded.model, loaded.manifest
    names = list(manifest.get("data", {}).get("validation_sequences") or [])
    missing = [n for n in names if not (args.data_dir / n).is_dir()]
    if not names or missing:
        print(f"odom_rescale: {loaded.path}: " + (f"{len(missing)} validation sequences not in {args.data_dir}"
              f" (first {missing[0]}; `gpr-loc simulate --benchmark train`)" if names else
              "its manifest names no validation sequences"), file=sys.stderr)
        return 2
    ts = held_out_set(manifest, model.cfg.sites, [args.data_dir / n for n in names], workers=args.threads)
    idx = np.arange(len(ts))
    device = torch.device("cpu")
    before = predict(model, ts, idx, device=device).astype(np.float64)
    gate = _kept(ts, args.saliency_weights_dir) if args.gated or args.stretch else None
    kept = gate if args.gated else np.ones(len(ts), dtype=bool)
    _, _, variance = calibrate(model, ts, idx[kept], device=device, min_m=args.min_m)
    if args.gated:
        _, _, variance = calibrate(model, ts, idx, device=device, scale=False)
    after = predict(model, ts, idx, device=device).astype(np.float64)
    true = ts.target_m.astype(np.float64)
    stretch = {}
    for r in fit_site_stretches(after, true, ts.site, ts.sites, gate) if args.stretch else []:
        if r.stretch is not None:  # the others keep the variance model calibrate fitted
            stretch[r.site], variance[r.site] = r.stretch, r.variance
    for s, site in enumerate(ts.sites):
        sel = ts.site == s
        if not sel.any():
            continue
        standing, moving = sel & (true < STANDING_M), sel & (true >= MOVING_M)
        factor = after[sel].sum() / before[sel].sum()
        gated = sel & kept & (true >= MOVING_M)
        gated_line = (f"; the kept moving pairs' {_bias_pct(before[gated], true[gated]):+.2f} % before, "
                      f"{_bias_pct(after[gated], true[gated]):+.2f} % after ({kept[sel].mean():.0%} kept)"
                      if args.gated and gated.any() else "")
        print(f"{site}: {int(sel.sum())} pairs, {standing.sum() / sel.sum():.1%} standing (read "
              f"{100 * before[standing].mean():.1f} cm on average); the moving pairs' scale bias "
              f"{_bias_pct(before[moving], true[moving]):+.2f} % before, {_bias_pct(after[moving], true[moving]):+.2f} "
              f"% after{gated_line}: scale x {factor:.4f}")
        if site in stretch:
            fit = gate & sel & (true >= MOVING_M)
            print(f"  stretched about {100 * stretch[site].pivot_m:.2f} cm by 1 / {stretch[site].slope:.4f} (the slope "
                  f"on its {int(fit.sum())} kept moving pairs); their scale bias then "
                  f"{_bias_pct(stretch[site].apply(np.maximum(after[fit], 0.0)), true[fit]):+.2f} %")
    doc = {k: v for k, v in manifest.items() if k not in ("format", "model_config", "weights_file", "weights_sha256",
                                                          "git_commit", "torch_version", "created_utc")}
    doc["variance_model"] = {k: v.to_list() for k, v in variance.items()}
    if stretch:
        doc["reading_stretch"] = {k: v.to_list() for k, v in stretch.items()}
    doc["rescaled"] = {"from": str(loaded.path), "min_m": args.min_m, "gated": args.gated, "stretch": args.stretch,
                       "by": "analyses/odom_rescale.py"}
    save_weights(args.out, model, doc)
    print(f"wrote {args.out}")
    return 0


def _kept(ts, saliency_dir: Path | None) -> np.ndarray:  # noqa: ANN001
    """(len(ts),) bool: the pairs of training set ``ts`` the HVS gate of ``saliency_dir`` (None: the shipped) keeps,
    at the graph's default threshold."""
    from gpr_eval.pipeline import ModelPaths, PipelineConfig
    from gpr_saliency.inference import SaliencyGate
    from gpr_training.odom.stretch import gate_kept

    return gate_kept(ts, SaliencyGate.from_file(ModelPaths(saliency_dir=saliency_dir).gate_path("hvs"), variant="hvs",
                                                threshold=PipelineConfig().saliency.threshold))


if __name__ == "__main__":
    sys.exit(main())
