"""`gpr-loc train MODEL`: train one of the project's networks, one subcommand per model.

    gpr-loc train odom [--out FILE] [--epochs N] [--data PATH ...] ...
    gpr-loc train saliency [--variants ...] [--labels held_out|crossfit] ... | --report
    gpr-loc train stretch [--odom-weights FILE] [--saliency-weights-dir DIR] [--out FILE]

`odom` trains GPR-OdomNet on the public training split (the benchmark's train seeds, generated
into --data-dir when missing) or on given CMU-GPR folders, and writes the weights with their
manifest (default: the shipped weights in src/gpr_odom/gpr_odom/weights/). `saliency` trains the gate on
its errors, and `stretch` then sets the odometry's reading stretch on the pairs that gate keeps.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

DEFAULT_DATA_DIR = Path("data/benchmark")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = "Train a network of the graph; `gpr-loc train MODEL --help` describes one."
    sub = parser.add_subparsers(dest="model", required=True, metavar="MODEL")
    odom = sub.add_parser(
        "odom",
        help="GPR-OdomNet: distance between the windows of a B-scan pair (labels from the total station)",
        description=(
            "Train GPR-OdomNet on labelled B-scan pairs: the benchmark's training split by default "
            "(sequences missing from --data-dir are generated first), or the CMU-GPR folders given "
            "with --data. Writes FILE (state dict), FILE.json (manifest: configs, data, metrics, commit, "
            "sha256) and FILE.log.jsonl (one line per epoch)."
        ),
    )
    _odom_arguments(odom)
    odom.set_defaults(run=_main_odom)
    from gpr_loc.commands.train_saliency import add_saliency_arguments, main_saliency

    saliency = sub.add_parser(
        "saliency",
        help="HVS-Net and its ablations HV/HS/VS: is a B-scan pair salient (labels: GPR-OdomNet's errors)",
        description=(
            "Train HVS-Net and its ablations on pairs labelled by GPR-OdomNet's error on pairs it did not "
            "train on, choose each decision threshold on validation sequences, write VARIANT.pt + .json "
            "(default: the shipped weights in src/gpr_saliency/gpr_saliency/weights/); or, with --report, "
            "print Table I and the classifier's precision/recall on the test split."
        ),
    )
    add_saliency_arguments(saliency)
    saliency.set_defaults(run=main_saliency)
    from gpr_loc.commands.train_stretch import add_stretch_arguments, main_stretch

    stretch = sub.add_parser(
        "stretch",
        help="GPR-OdomNet's reading stretch: each site's estimates to slope 1 on the pairs the HVS gate keeps",
        description=(
            "After `gpr-loc train saliency`: on GPR-OdomNet's held-out training sequences (and any "
            "--extra-sequences, subsurfaces it never trained on), fit each site's "
            "slope of estimate on truth over the moving pairs the HVS gate keeps, and write the stretch that "
            "undoes it (about those pairs' mean estimate, so the site's scale stays) and the variance model of "
            "the stretched estimates into the weights' manifest (the weights are unchanged)."
        ),
    )
    add_stretch_arguments(stretch)
    stretch.set_defaults(run=main_stretch)


def main(args: argparse.Namespace) -> int:
    run: Callable[[argparse.Namespace], int] = args.run
    return run(args)


# --- odom ---------------------------------------------------------------------------------------------


def _odom_arguments(p: argparse.ArgumentParser) -> None:
    from gpr_odom.config import ARCHITECTURES, ModelConfig
    from gpr_training.odom.config import LOSSES, TrainConfig

    d = TrainConfig()
    p.add_argument("--architecture", choices=ARCHITECTURES, default=ModelConfig().architecture,
                   help="paper: the paper's dissimilarity and similarity paths (the shipped reader); block: one CNN "
                        f"over the pair's traces in squared time (default {ModelConfig().architecture})")
    p.add_argument("--out", type=Path, default=None, metavar="FILE",
                   help="weights file to write (default: the shipped weights, "
                        "src/gpr_odom/gpr_odom/weights/odomnet.pt)")
    p.add_argument("--data", type=Path, nargs="+", default=None, metavar="PATH",
                   help="CMU-GPR sequence folders, or folders holding them "
                        "(default: the benchmark train split)")
    p.add_argument("--data-dir", type=Path, default=DEFAULT_DATA_DIR, metavar="DIR",
                   help="where the benchmark sequences are, generated there when missing "
                        f"(default {DEFAULT_DATA_DIR})")
    p.add_argument("--benchmark", type=Path, default=None, metavar="YAML",
                   help="benchmark file (default: gpr_sim's)")
    p.add_argument("--sites", nargs="+", default=None, metavar="SITE", help="train on these sites only")
    add_params_argument(p)
    p.add_argument("--epochs", type=int, default=d.epochs, help=f"most epochs (default {d.epochs})")
    p.add_argument("--seed", type=int, default=d.seed, help=f"training seed (default {d.seed})")
    p.add_argument("--batch-size", type=int, default=d.batch_size,
                   help=f"pairs per step (default {d.batch_size})")
    p.add_argument("--lr", type=float, default=d.lr, help=f"learning rate (default {d.lr})")
    p.add_argument("--pairs-per-epoch", type=int, default=d.pairs_per_epoch, metavar="N",
                   help="training pairs cut from the trace streams per epoch, any offset and speed factor "
                        f"(0: one pass over the fixed pairs; default {d.pairs_per_epoch})")
    p.add_argument("--loss", choices=LOSSES, default=d.loss,
                   help="rmse; huber: errors beyond --huber-delta count linearly (nearer the median than the mean); "
                        "or beta_nll: the network also regresses its own variance, and pairs it cannot read "
                        f"weigh less (default {d.loss})")
    p.add_argument("--huber-delta", type=float, default=d.huber_delta_m, metavar="M",
                   help=f"huber: the error in metres up to which the loss is quadratic (default {d.huber_delta_m:g})")
    p.add_argument("--speed-balance", type=float, default=d.speed_balance, metavar="ALPHA",
                   help="each training pair's loss weighted by the rarity of its true distance (2 cm bins) to the "
                        "power ALPHA, a flatter prior for the network (0: off, 1: every bin alike; "
                        f"default {d.speed_balance:g})")
    p.add_argument("--model-set", action="extend", nargs="+", default=[], metavar="FIELD=VALUE",
                   help="ModelConfig fields over the architecture's defaults, values read as YAML (depth_pool=2, "
                        "'channels=[16, 32, 64, 64]'); repeatable (default: none)")
    p.add_argument("--patience", type=int, default=d.patience,
                   help=f"early-stopping patience (default {d.patience})")
    p.add_argument("--val-sequences", type=int, default=d.val_sequences, metavar="N",
                   help="whole sequences per site held out for validation, the last of each site "
                        f"(0: the tail of every sequence instead; default {d.val_sequences})")
    p.add_argument("--time-budget", type=float, default=d.time_budget_s, metavar="S",
                   help="stop training after S seconds, keeping the best epoch "
                        f"(default {d.time_budget_s:g})")
    p.add_argument("--threads", type=int, default=d.num_threads,
                   help=f"CPU threads of torch, and processes that preprocess the sequences (default {d.num_threads})")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default=d.device,
                   help="auto: cuda when present, else cpu (default auto)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def add_params_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="the graph's parameters YAML whose gpr_preproc section the training data is preprocessed "
                        "with (its fields that differ from the defaults change every site's preset; default: none)")


def preproc_overrides(path: Path | None) -> dict:
    """The gpr_preproc fields a parameters file sets to other than their defaults (empty without a file)."""
    if path is None:
        return {}
    from gpr_graph.params import load_params_file
    from gpr_preproc.config import PreprocConfig

    section = load_params_file(path).get("gpr_preproc")
    defaults = PreprocConfig().to_mapping()
    return {k: v for k, v in (section.to_mapping() if section else {}).items() if v != defaults[k]}


def _benchmark_folders(args: argparse.Namespace) -> tuple[list[Path], dict[str, list[int]]]:
    from gpr_sim.benchmark import ensure_folders, load_benchmark

    bench = load_benchmark(args.benchmark)
    entries = [s for s in bench.select(split="train") if args.sites is None or s.site in args.sites]
    seeds: dict[str, list[int]] = {}
    for entry in entries:
        seeds.setdefault(entry.site, []).append(entry.seed)
    return ensure_folders(entries, args.data_dir), seeds


def _distances_line(ts, tcfg) -> str:
    """One line on the training pairs' true distances: their spread and how unevenly the bins of
    ``speed_balance_bin_m`` up to the 99th percentile distance hold them (what ``--speed-balance`` flattens)."""
    import numpy as np

    from gpr_training.odom.train import SpeedWeights

    target = ts.target_m[~ts.is_val]  # unsigned
    if target.size == 0:
        return "no training pairs"
    sw = SpeedWeights.fit(target, alpha=tcfg.speed_balance, bin_m=tcfg.speed_balance_bin_m,
                          max_weight=tcfg.speed_balance_max_weight)
    inner = sw.share[1 : max(int(np.quantile(target, 0.99) // tcfg.speed_balance_bin_m), 2)] * 100
    line = (f"training distances: mean {target.mean() * 100:.1f} cm, spread {target.std() * 100:.1f} cm, "
            f"{sw.share[0] * 100:.1f} % in the first {tcfg.speed_balance_bin_m * 100:g} cm bin (standing), the bins "
            f"after it up to the 99th percentile {inner.min():.1f}-{inner.max():.1f} % each")
    if tcfg.speed_balance > 0:
        w = sw(target)
        line += f"; --speed-balance {tcfg.speed_balance:g}: loss weights {w.min():.2f}-{w.max():.2f} (mean 1)"
    return line


def _main_odom(args: argparse.Namespace) -> int:
    from gpr_common.errors import ConfigError
    from gpr_odom.config import SITES, ModelConfig
    from gpr_training.odom.config import LabelConfig, TrainConfig

    if args.sites is not None and set(args.sites) - set(SITES):
        unknown = ", ".join(sorted(set(args.sites) - set(SITES)))
        raise ConfigError(f"--sites: unknown {unknown} (known: {', '.join(SITES)})")
    from gpr_odom.weights import save_weights, shipped_weights_path
    from gpr_preproc.config import PreprocConfig
    from gpr_training.manifest import training_manifest
    from gpr_training.odom.dataset import find_sequence_folders, load_pairs
    from gpr_training.odom.train import assemble, train_odomnet
    from gpr_training.splits import validation_sequences

    tcfg = TrainConfig(seed=args.seed, epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                       patience=args.patience, time_budget_s=args.time_budget, num_threads=args.threads,
                       device=args.device, val_sequences=args.val_sequences, pairs_per_epoch=args.pairs_per_epoch,
                       loss=args.loss, huber_delta_m=args.huber_delta,
                       speed_balance=args.speed_balance)
    overrides = preproc_overrides(args.params)
    mcfg = ModelConfig.from_items(args.model_set, option="--model-set", architecture=args.architecture,
                                  variance_head=tcfg.loss == "beta_nll")
    lcfg, pcfg = LabelConfig(), PreprocConfig(**overrides)
    out = args.out if args.out is not None else shipped_weights_path()
    t0 = time.monotonic()
    if args.data:
        folders, seeds = find_sequence_folders(args.data), None
    else:
        folders, seeds = _benchmark_folders(args)
    t_data = time.monotonic()
    pairs = load_pairs(folders, labels=lcfg, progress=not args.no_progress, preproc_overrides=overrides,
                       workers=args.threads)
    val_names = validation_sequences([sp.name for sp in pairs], [sp.site for sp in pairs], tcfg.val_sequences)
    ts = assemble(pairs, sites=mcfg.sites, val_fraction=tcfg.val_fraction, window_traces=pcfg.window_traces,
                  pair_step_traces=pcfg.pair_step_traces, val_sequences=val_names or None)
    t_pairs = time.monotonic()
    print(f"{len(folders)} sequences, {len(ts)} labelled pairs ({int(ts.is_val.sum())} validation"
          f"{f' on {len(val_names)} held-out sequences' if val_names else ', the tail of every sequence'}), "
          f"pairs built in {t_pairs - t_data:.0f} s")
    print(_distances_line(ts, tcfg))
    log_path = out.with_suffix(".log.jsonl")
    result = train_odomnet(ts, model_cfg=mcfg, train_cfg=tcfg, progress=not args.no_progress,
                           log_path=log_path)
    result.metrics["wall_time_s"] = round(time.monotonic() - t0, 1)
    manifest = training_manifest(
        preproc_config=pcfg.to_mapping(),
        preproc_note="each sequence is preprocessed with PreprocConfig.for_site(its site): SEC gain per site",
        label_config=lcfg, train_config=tcfg, seeds=seeds,
        sequences=[n for n in ts.names if n not in val_names], validation_sequences=val_names,
        metrics=result.metrics, history=result.history,
        variance_model={k: v.to_list() for k, v in result.variance_model.items()},
    )
    mpath = save_weights(out, result.model, manifest)
    m = result.metrics
    print(f"best epoch {m['best_epoch']} of {m['epochs_run']} ({m['stop_reason']}), "
          f"validation RMSE {m['val_rmse_m'] * 100:.2f} cm (blind {m['val_rmse_blind_m'] * 100:.2f} cm), "
          f"training {m['train_time_s']:.0f} s, total {m['wall_time_s']:.0f} s on {m['device']}")
    for site in mcfg.sites:
        row = m.get(f"val_{site}")
        if row:
            g, w = row["gpr"], row["wheel"]
            print(f"  {site:8s} val: GPR RMSE {g['rmse_cm']:.2f} cm, "
                  f"|bias| {g['mean_abs_bias_pct']:.2f} %  | "
                  f"wheel RMSE {w['rmse_cm']:.2f} cm, |bias| {w['mean_abs_bias_pct']:.2f} %")
    print(f"wrote {out}, {mpath} and {log_path}")
    return 0
