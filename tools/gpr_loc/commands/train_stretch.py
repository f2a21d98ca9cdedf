"""`gpr-loc train stretch`: each site's GPR-OdomNet estimates stretched to slope 1 on the pairs the gate keeps.

    gpr-loc train stretch [--odom-weights FILE] [--saliency-weights-dir DIR] [--out FILE] [--data-dir DIR]
                          [--extra-sequences DIR ...] [--no-held-out]

The last step of `make train`, after `gpr-loc train saliency`: `gpr_training.odom.stretch` says what and why.
Writes the manifest's ``reading_stretch`` and the refitted per-site ``variance_model`` (the weights themselves
are unchanged), in place or into --out.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

DEFAULT_DATA_DIR = Path("data/benchmark")


def add_stretch_arguments(p: argparse.ArgumentParser) -> None:
    from gpr_loc.commands.train import add_params_argument
    from gpr_training.odom.stretch import MIN_PAIRS, MOVING_M

    p.add_argument("--odom-weights", type=Path, default=None, metavar="FILE",
                   help="GPR-OdomNet weights whose manifest gets the stretch (default: the shipped ones)")
    p.add_argument("--saliency-weights-dir", type=Path, default=None, metavar="DIR",
                   help="folder of the HVS-Net weights hvs.pt whose decisions pick the pairs (default: the shipped)")
    p.add_argument("--out", type=Path, default=None, metavar="FILE",
                   help="write the weights and the new manifest here (default: the manifest of --odom-weights, "
                        "in place)")
    p.add_argument("--data-dir", type=Path, default=DEFAULT_DATA_DIR, metavar="DIR",
                   help="where the manifest's held-out training sequences are (`gpr-loc simulate --benchmark "
                        f"train` makes them; default {DEFAULT_DATA_DIR})")
    p.add_argument("--min-pairs", type=int, default=MIN_PAIRS, metavar="N",
                   help=f"a site with fewer gate-kept pairs of at least {MOVING_M * 100:g} cm keeps its estimates "
                        f"(default {MIN_PAIRS})")
    p.add_argument("--extra-sequences", type=Path, nargs="+", default=[], metavar="DIR",
                   help="more labelled CMU-GPR sequences (folders, or folders holding them) to fit on beside the "
                        "held-out ones: subsurfaces the network never trained on, such as your own surveyed runs")
    p.add_argument("--no-held-out", action="store_true",
                   help="fit on --extra-sequences only, without the manifest's held-out training sequences")
    add_params_argument(p)
    p.add_argument("--threads", type=int, default=2, metavar="N", help="preprocessing processes (default 2)")


def main_stretch(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from gpr_common.errors import ConfigError
    from gpr_loc.commands.train import preproc_overrides
    from gpr_odom.weights import git_commit, load_weights, save_weights
    from gpr_saliency.inference import SaliencyGate
    from gpr_saliency.weights import shipped_weights_path as shipped_gate_path
    from gpr_training.odom.dataset import find_sequence_folders
    from gpr_training.odom.stretch import fit_site_stretches, gate_kept, held_out_set
    from gpr_training.odom.train import predict

    t0 = time.monotonic()
    loaded = load_weights(args.odom_weights)
    model, manifest = loaded.model, dict(loaded.manifest)
    held_out = [] if args.no_held_out else _held_out_folders(loaded.path, manifest, args.data_dir)
    named, extra = {f.name for f in held_out}, []
    for f in find_sequence_folders(args.extra_sequences) if args.extra_sequences else []:
        if f.name not in named:  # each sequence once, however often it is named
            named.add(f.name)
            extra.append(f)
    if not held_out and not extra:
        raise ConfigError("gpr-loc train stretch: --no-held-out leaves nothing to fit on: name --extra-sequences")
    trained = set(manifest.get("data", {}).get("sequences") or [])
    if seen := [f for f in extra if f.name in trained]:
        raise ConfigError(f"{seen[0]}: GPR-OdomNet trained on this sequence ({len(seen)} of --extra-sequences "
                          f"are in its manifest's data.sequences); fit on subsurfaces it never saw")
    folders = held_out + extra
    gate_path = args.saliency_weights_dir / "hvs.pt" if args.saliency_weights_dir else shipped_gate_path("hvs")
    gate = SaliencyGate.from_file(gate_path, variant="hvs")
    ts = held_out_set(manifest, model.cfg.sites, folders,
                      preproc_overrides=preproc_overrides(args.params), workers=args.threads)
    est = predict(model, ts, np.arange(len(ts)), device=torch.device("cpu"))
    kept = gate_kept(ts, gate)
    results = fit_site_stretches(est, ts.target_m, ts.site, model.cfg.sites, kept, min_pairs=args.min_pairs,
                                 sequence=ts.sequence)

    stretches, variance, intervals = {}, dict(manifest["variance_model"]), {}
    for r in results:
        if r.variance is not None:
            variance[r.site] = r.variance.to_list()
        if r.stretch is None:
            print(f"  {r.site:8s} not stretched: {r.reason}")
            continue
        stretches[r.site] = r.stretch.to_list()
        intervals[r.site] = [round(x, 4) for x in r.slope_interval]
        print(f"  {r.site:8s} slope {r.stretch.slope:.4f} on {r.n_fit} gate-kept moving pairs (90 % over its "
              f"{r.n_sequences} sequences {r.slope_interval[0]:.3f}-{r.slope_interval[1]:.3f}): stretched by "
              f"1 / {r.stretch.slope:.4f} about {100 * r.stretch.pivot_m:.2f} cm; variance floor "
              f"{100 * np.sqrt(r.variance.floor_m2):.2f} cm, relative {100 * r.variance.rel:.2f} %")
    manifest.update(reading_stretch=stretches, variance_model=variance,
                    reading_stretch_fit={"gate": gate.model_id, "sequences": len(folders),
                                         "held_out_sequences": len(held_out),
                                         "extra_sequences": [f.name for f in extra],
                                         "slope_interval_90": intervals,
                                         "min_pairs": args.min_pairs, "git_commit": git_commit()})
    out = args.out if args.out is not None else loaded.path
    rewritten = ("format", "model_config", "weights_file", "weights_sha256", "torch_version", "created_utc")
    mpath = save_weights(out, model, {k: v for k, v in manifest.items() if k not in rewritten})
    print(f"{len(held_out)} held-out training sequences and {len(extra)} more, {len(ts)} pairs, {kept.mean():.0%} "
          f"kept by {gate.model_id}; wrote {mpath} in {time.monotonic() - t0:.0f} s")
    return 0


def _held_out_folders(path: Path, manifest: dict, data_dir: Path) -> list[Path]:
    """The folders of the weights' held-out training sequences (their manifest's data.validation_sequences) in
    ``data_dir``; ConfigError, naming the first, when any is missing."""
    from gpr_common.errors import ConfigError

    names = list(manifest.get("data", {}).get("validation_sequences") or [])
    if not names:
        raise ConfigError(f"{path}: its manifest names no held-out training sequences (data."
                          "validation_sequences): train it with `gpr-loc train odom`, or fit with --no-held-out "
                          "--extra-sequences")
    missing = [n for n in names if not (data_dir / n).is_dir()]
    if missing:
        raise ConfigError(f"{path}: {len(missing)} of its held-out training sequences are not in "
                          f"{data_dir} (first {missing[0]}); `gpr-loc simulate --benchmark train` makes them")
    return [data_dir / n for n in names]
