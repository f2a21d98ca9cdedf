"""`gpr-loc train saliency`: train HVS-Net and its ablations, or (``--report``) print Table I.

    gpr-loc train saliency [--variants hvs hv hs vs] [--labels held_out|crossfit] ...
    gpr-loc train saliency --report [--json FILE]

Training reads the benchmark's training split (generated into --data-dir when missing) or the
CMU-GPR folders of --data, labels the pairs by the odometry model's error on pairs it did not
train on (`gpr_training.saliency.labels`), trains every variant, chooses each one's decision threshold
on the validation sequences and writes ``VARIANT.pt`` + ``VARIANT.json`` (+ ``.log.jsonl``),
by default the shipped weights in src/gpr_saliency/gpr_saliency/weights/.

``--report`` trains nothing: on the public test split (or --data) it runs the shipped
GPR-OdomNet and the four gates and prints the paper's Table I (displacement RMSE per site and
overall on all pairs and on each gate's kept pairs, with the fraction kept), the classifier's
precision and recall against the test labels (same rule, same odometry model) and the class
balance. Helpers of `gpr_loc.commands.train` (registered there as the ``saliency`` model).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

DEFAULT_DATA_DIR = Path("data/benchmark")


def add_saliency_arguments(p: argparse.ArgumentParser) -> None:
    from gpr_loc.commands.train import add_params_argument
    from gpr_saliency.config import VARIANTS
    from gpr_training.saliency.config import SaliencyLabelConfig, SaliencyTrainConfig

    d, lab = SaliencyTrainConfig(), SaliencyLabelConfig()
    add_params_argument(p)
    p.add_argument(
        "--report",
        action="store_true",
        help="train nothing: print Table I and precision/recall on the test split with the shipped weights",
    )
    p.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help="--report: also write the figures as JSON"
    )
    p.add_argument(
        "--weights-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="where VARIANT.pt are written (training) or read (--report); default: the shipped ones",
    )
    p.add_argument(
        "--odom-weights",
        type=Path,
        default=None,
        metavar="FILE",
        help="GPR-OdomNet weights whose errors label the pairs (default: the shipped ones)",
    )
    p.add_argument(
        "--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS), help="variants (default all)"
    )
    p.add_argument(
        "--labels",
        choices=("crossfit", "held_out"),
        default=d.labels,
        help="crossfit (default): train --folds GPR-OdomNets, each predicting the fold of sequences it "
        "left out (every pair labelled); held_out: the --odom-weights model on its own validation "
        "pairs only (no extra training, a sixth of the pairs)",
    )
    p.add_argument("--folds", type=int, default=lab.folds, help=f"cross-fitting folds (default {lab.folds})")
    p.add_argument(
        "--estimates",
        type=Path,
        default=None,
        metavar="FILE.npz",
        help="reuse the odometry estimates stored in FILE (same sequences and label source) instead of "
        "computing them, or store them there when FILE does not exist",
    )
    p.add_argument(
        "--max-error",
        type=float,
        default=lab.max_error_m,
        metavar="M",
        help=f"salient when the odometry error is below M metres (default {lab.max_error_m:g})",
    )
    p.add_argument(
        "--speed-factors",
        type=float,
        nargs="*",
        default=list(lab.speed_factors),
        metavar="A",
        help="also demand the right distance from every pair cut again at these speed factors, within "
        "A x --max-error (default: " + (" ".join(f"{a:g}" for a in lab.speed_factors) or "none") + ")",
    )
    p.add_argument(
        "--data",
        type=Path,
        nargs="+",
        default=None,
        metavar="PATH",
        help="CMU-GPR sequence folders, or folders holding them (default: the benchmark split)",
    )
    p.add_argument(
        "--data-dir",
        type=Path,
        default=DEFAULT_DATA_DIR,
        metavar="DIR",
        help=f"where the benchmark sequences are (generated when missing; default {DEFAULT_DATA_DIR})",
    )
    p.add_argument(
        "--benchmark", type=Path, default=None, metavar="YAML", help="benchmark file (default: gpr_sim's)"
    )
    p.add_argument(
        "--epochs", type=int, default=d.epochs, help=f"most epochs per variant (default {d.epochs})"
    )
    p.add_argument(
        "--pairs-per-epoch", type=int, default=d.pairs_per_epoch, metavar="N",
        help=f"training pairs drawn afresh for each epoch (0: all of them; default {d.pairs_per_epoch})",
    )
    p.add_argument(
        "--val-sequences", type=int, default=d.val_sequences_per_site, metavar="N",
        help="the last N training sequences of every site held out for early stopping and the decision threshold "
        f"(default {d.val_sequences_per_site})",
    )
    p.add_argument("--seed", type=int, default=d.seed, help=f"training seed (default {d.seed})")
    p.add_argument(
        "--time-budget",
        type=float,
        default=d.time_budget_s,
        metavar="S",
        help=f"training time per variant (default {d.time_budget_s:g} s)",
    )
    p.add_argument(
        "--odom-epochs", type=int, default=d.odom_epochs,
        help=f"crossfit: epochs of each fold's odometry model (default {d.odom_epochs})",
    )
    p.add_argument(
        "--odom-time-budget",
        type=float,
        default=d.odom_time_budget_s,
        metavar="S",
        help=f"crossfit: safety cap on each fold's odometry training (default {d.odom_time_budget_s:g} s)",
    )
    p.add_argument(
        "--threads", type=int, default=d.num_threads,
        help=f"CPU threads of torch, and processes that preprocess the sequences (default {d.num_threads})",
    )
    p.add_argument(
        "--device",
        choices=("auto", "cpu", "cuda"),
        default=d.device,
        help="auto: cuda when present, else cpu (default auto)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def split_folders(args: argparse.Namespace, split: str) -> tuple[list[Path], dict[str, list[int]] | None]:
    """The sequence folders of --data, or of the benchmark's ``split`` (generating missing ones)."""
    from gpr_training.odom.dataset import find_sequence_folders

    if args.data:
        return find_sequence_folders(args.data), None
    from gpr_sim.benchmark import ensure_folders, load_benchmark

    entries = load_benchmark(args.benchmark).select(split=split)
    seeds: dict[str, list[int]] = {}
    for entry in entries:
        seeds.setdefault(entry.site, []).append(entry.seed)
    return ensure_folders(entries, args.data_dir), seeds


def reflector_labels(folders: list[Path], pairs: list, *, min_snr: float) -> list[np.ndarray] | None:
    """The comparison rule's labels (one (N,) bool array per sequence), or None when a folder has no truth
    sidecar (real data)."""
    from gpr_sim.truth import load_truth, truth_path
    from gpr_training.saliency.labels import reflector_energy_labels, reflector_snr

    if not all(truth_path(f).is_file() for f in folders):
        return None
    out = []
    for folder, sp in zip(folders, pairs, strict=True):
        truth = load_truth(folder)
        snr = reflector_snr(
            truth.trace_t_ns,
            truth.trace_reflector_energy,
            sp.t_prev_ns,
            sp.t_curr_ns,
            noise_sigma_counts=float(truth.noise_sigma_counts),
            samples_per_trace=201,
            window_traces=int(sp.windows.shape[-1]),
        )
        out.append(reflector_energy_labels(snr, min_snr=min_snr))
    return out


def save_estimates(path: Path, pairs: list, est: list, source: dict) -> None:
    """The label source's `gpr_training.saliency.train.PairEstimates`, (F, N) arrays per sequence by name, and its
    description (which names the speed factors)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for sp, e in zip(pairs, est, strict=True):
        arrays[f"est/{sp.name}"], arrays[f"true/{sp.name}"] = e.est_m, e.true_m
    np.savez(path, source=np.array(json.dumps(source)), **arrays)


def load_estimates(
    path: Path, pairs: list, *, kind: str, speed_factors: tuple[float, ...]
) -> tuple[list, dict] | None:
    """Estimates stored by `save_estimates` for these sequences, this label source and these speed factors,
    or None (file absent). A file for other sequences, another source, other factors or other pair
    counts is a LabelError.
    """
    from gpr_training.errors import LabelError
    from gpr_training.saliency.train import PairEstimates

    if not path.is_file():
        return None
    factors = (1.0, *speed_factors)
    with np.load(path, allow_pickle=False) as doc:
        source = json.loads(str(doc["source"]))
        if source.get("kind") != kind:
            raise LabelError(f"{path}: holds {source.get('kind')!r} estimates, not {kind!r}")
        stored = (1.0, *source.get("speed_factors", ()))
        if stored != factors:
            raise LabelError(
                f"{path}: holds estimates at speed factors {list(stored)}, not {list(factors)} "
                "(name another --estimates file)"
            )
        out = []
        for sp in pairs:
            key = f"est/{sp.name}"
            if key not in doc.files or doc[key].shape[-1:] != (len(sp),):
                raise LabelError(f"{path}: no estimates of {len(sp)} pairs for {sp.name}")
            est = np.atleast_2d(doc[key].astype(np.float64))
            if f"true/{sp.name}" in doc.files:
                true = doc[f"true/{sp.name}"].astype(np.float64)
            else:  # written before the speed factors: the pairs as recorded only
                true = np.where(sp.labels.valid, np.abs(sp.labels.dist_m), np.nan)[None, :]
            if est.shape != (len(factors), len(sp)) or true.shape != est.shape:
                want = (len(factors), len(sp))
                raise LabelError(f"{path}: estimates of {sp.name} have shape {est.shape}, not {want}")
            out.append(PairEstimates(factors=factors, est_m=est, true_m=true))
    return out, source


def _balance_text(balance: dict) -> str:
    return ", ".join(f"{k} {b.n_salient}/{b.n_pairs} ({b.salient_fraction:.2f})" for k, b in balance.items())


def main_saliency(args: argparse.Namespace) -> int:
    return _report(args) if args.report else _train(args)


def _weights_path(args: argparse.Namespace, variant: str) -> Path:
    from gpr_saliency.weights import shipped_weights_path

    return (
        args.weights_dir / f"{variant}.pt" if args.weights_dir is not None else shipped_weights_path(variant)
    )


def _train(args: argparse.Namespace) -> int:
    from gpr_saliency.config import HvsModelConfig
    from gpr_saliency.weights import save_weights
    from gpr_training.manifest import training_manifest
    from gpr_training.odom.config import TrainConfig as OdomTrainConfig
    from gpr_training.odom.dataset import load_pairs
    from gpr_training.saliency.config import SaliencyLabelConfig, SaliencyTrainConfig
    from gpr_training.saliency.labels import class_balance
    from gpr_training.saliency.train import (
        build_set,
        choose_threshold,
        crossfit_estimates,
        held_out_estimates,
        train_hvsnet,
    )

    tcfg = SaliencyTrainConfig(
        labels=args.labels,
        seed=args.seed,
        epochs=args.epochs,
        pairs_per_epoch=args.pairs_per_epoch,
        val_sequences_per_site=args.val_sequences,
        time_budget_s=args.time_budget,
        odom_epochs=args.odom_epochs,
        odom_time_budget_s=args.odom_time_budget,
        num_threads=args.threads,
        device=args.device,
    )
    lcfg = SaliencyLabelConfig(
        max_error_m=args.max_error, folds=args.folds, speed_factors=tuple(args.speed_factors)
    )
    progress = not args.no_progress
    t0 = time.monotonic()
    from gpr_loc.commands.train import preproc_overrides

    folders, seeds = split_folders(args, "train")
    pairs = load_pairs(
        folders, progress=progress, preproc_overrides=preproc_overrides(args.params), workers=args.threads
    )
    t_pairs = time.monotonic()
    print(f"{len(folders)} sequences, {sum(len(sp) for sp in pairs)} pairs built in {t_pairs - t0:.0f} s")
    cached = (
        load_estimates(args.estimates, pairs, kind=tcfg.labels, speed_factors=lcfg.speed_factors)
        if args.estimates is not None
        else None
    )
    if cached is not None:
        est, source = cached
        print(f"odometry estimates from {args.estimates}")
    elif tcfg.labels == "crossfit":
        odom_tcfg = OdomTrainConfig(
            epochs=tcfg.odom_epochs,
            time_budget_s=tcfg.odom_time_budget_s,
            num_threads=tcfg.num_threads,
            device=tcfg.device,
            seed=tcfg.seed,
        )
        est, source = crossfit_estimates(
            pairs, folds=lcfg.folds, odom_train_cfg=odom_tcfg, speed_factors=lcfg.speed_factors, progress=progress
        )
    else:
        est, source = held_out_estimates(
            pairs, args.odom_weights, speed_factors=lcfg.speed_factors, seed=tcfg.seed
        )
    if args.estimates is not None and cached is None:
        save_estimates(args.estimates, pairs, est, source)
        print(f"wrote the odometry estimates to {args.estimates}")
    data = build_set(pairs, est, label_cfg=lcfg, val_per_site=tcfg.val_sequences_per_site)
    balance = data.balance()
    print(
        f"labels ({source['kind']}, salient when |odometry error| < {lcfg.max_error_m * 100:g} cm"
        + "".join(f", and < {a * lcfg.max_error_m * 100:g} cm at {a:g}x" for a in lcfg.speed_factors)
        + "): "
        f"{len(data)} pairs, {int(data.is_val.sum())} on validation sequences; estimates in "
        f"{time.monotonic() - t_pairs:.0f} s"
    )
    for part in ("train", "val"):
        print(
            f"  {part:5s} "
            + ", ".join(
                f"{k} {v['n_salient']}/{v['n_pairs']} ({v['salient_fraction']:.2f})"
                for k, v in balance[part].items()
            )
        )
    comparison = None
    refl = reflector_labels(folders, pairs, min_snr=lcfg.min_reflector_snr)
    if refl is not None:  # the same pairs, in build_set's order
        used = [r[sp.labels.valid & e.complete] for r, sp, e in zip(refl, pairs, est, strict=True)]
        refl_labels = np.concatenate(used)
        refl_balance = class_balance(refl_labels, data.site_names())
        agreement = float(np.mean(refl_labels == data.salient))
        print(
            f"  comparison rule (reflector echo SNR > {lcfg.min_reflector_snr:g}): "
            f"{_balance_text(refl_balance)}; "
            f"agrees with the labels on {agreement:.2f} of the pairs"
        )
        comparison = {
            "rule": "reflector_energy",
            "min_reflector_snr": lcfg.min_reflector_snr,
            "agreement": agreement,
            "class_balance": {
                k: {"n_pairs": b.n_pairs, "n_salient": b.n_salient} for k, b in refl_balance.items()
            },
        }
    val_idx = np.flatnonzero(data.is_val)
    for variant in args.variants:
        mcfg = HvsModelConfig(variant=variant)
        out = _weights_path(args, variant)
        log_path = out.with_suffix(".log.jsonl")
        result = train_hvsnet(data, model_cfg=mcfg, train_cfg=tcfg, progress=progress, log_path=log_path)
        choice = choose_threshold(
            result.val_scores,
            data.error_m[val_idx],
            data.site_names(val_idx),
            min_keep_fraction=tcfg.min_keep_fraction,
            min_site_keep_fraction=tcfg.min_site_keep_fraction,
        )
        rule = (f"lowest mean over sites of RMSE(kept)/RMSE(all) of the odometry error on the validation pairs, "
                f"keeping >= {tcfg.min_keep_fraction:g} of all and >= {tcfg.min_site_keep_fraction:g} of every "
                "site's pairs")
        manifest = training_manifest(
            decision_threshold=choice.threshold, threshold_selection={"rule": rule, **choice.as_dict()},
            label_source=source, class_balance=balance, comparison_rule=comparison,
            label_config=lcfg, train_config=tcfg, seeds=seeds, sequences=data.names,
            validation_sequences=sorted({data.names[i] for i in data.sequence[val_idx]}),
            metrics=result.metrics, history=result.history,
        )
        mpath = save_weights(out, result.model, manifest)
        m = result.metrics
        print(
            f"{variant.upper():4s} best epoch {m['best_epoch']}/{m['epochs_run']} ({m['stop_reason']}), "
            f"val AUC {m['val_auc']:.3f}, threshold {choice.threshold:.3f} keeps {choice.keep_fraction:.2f}: "
            f"val RMSE {choice.rmse_all_m * 100:.2f} -> {choice.rmse_kept_m * 100:.2f} cm; "
            f"{m['train_time_s']:.0f} s; wrote {out.name}, {mpath.name}"
        )
    print(f"total {time.monotonic() - t0:.0f} s")
    return 0


def _report(args: argparse.Namespace) -> int:
    from gpr_odom.inference import OdomEstimator
    from gpr_odom.velocity import direction_from_displacement
    from gpr_saliency.inference import SaliencyGate
    from gpr_saliency.weights import read_manifest
    from gpr_training.odom.dataset import load_pairs
    from gpr_training.saliency.config import SaliencyLabelConfig
    from gpr_training.saliency.evaluation import (
        classifier_scores,
        format_classifier_scores,
        format_table_one,
        table_one,
    )
    from gpr_training.saliency.labels import class_balance, odom_error_labels

    t0 = time.monotonic()
    from gpr_loc.commands.train import preproc_overrides

    folders, _ = split_folders(args, "test")
    pairs = load_pairs(folders, progress=not args.no_progress, preproc_overrides=preproc_overrides(args.params))
    gates = {
        v: SaliencyGate.from_file(_weights_path(args, v), variant=v, num_threads=args.threads)
        for v in args.variants
    }
    max_error_m = float(read_manifest(_weights_path(args, args.variants[0]))["label_config"]["max_error_m"])
    est, true, valid, site, decisions = [], [], [], [], {v: [] for v in gates}
    odom_id = ""
    for sp in pairs:
        odom = OdomEstimator.from_file(args.odom_weights, site=sp.site, num_threads=args.threads)
        odom_id = odom.model_id
        prev = sp.windows[sp.prev_idx].astype(np.float32)
        curr = sp.windows[sp.curr_idx].astype(np.float32)
        dist_m, _ = odom.estimate_batch(prev, curr)
        # the network's unsigned distance with the wheel encoder's sign, as gpr_training.odom.metrics compares it
        est.append(direction_from_displacement(np.nan_to_num(sp.labels.wheel_m)) * dist_m)
        true.append(sp.labels.dist_m)
        valid.append(sp.labels.valid)
        site.append(np.full(len(sp), sp.site, dtype=object))
        for v, gate in gates.items():
            decisions[v].append(gate.decide_batch(prev, curr)[1])
    c = np.concatenate
    est_m, true_m, mask, sites = c(est), c(true), c(valid), c(site)
    kept = {v: c(d) for v, d in decisions.items()}
    labels, _ = odom_error_labels(np.abs(est_m), true_m, mask, max_error_m=max_error_m)
    table = table_one(est_m, true_m, sites, kept, mask=mask)
    scores = {v: classifier_scores(labels, kept[v], sites, mask=mask) for v in gates}
    balance = class_balance(labels, sites, mask=mask)
    print(
        f"{'--data' if args.data else 'test split'}: {len(pairs)} sequences, {int(mask.sum())} labelled "
        f"pairs; odometry {odom_id}; gates " + ", ".join(g.model_id for g in gates.values())
    )
    print(format_table_one(table))
    print()
    print(format_classifier_scores(scores))
    print()
    print(f"labels (salient when |odometry error| < {max_error_m * 100:g} cm): {_balance_text(balance)}")
    refl = reflector_labels(folders, pairs, min_snr=SaliencyLabelConfig().min_reflector_snr)
    refl_doc = None
    if refl is not None:
        refl_labels = np.concatenate(refl)
        refl_balance = class_balance(refl_labels, sites, mask=mask)
        agree = classifier_scores(refl_labels, labels, sites, mask=mask)["overall"]
        refl_scores = {v: classifier_scores(refl_labels, kept[v], sites, mask=mask) for v in gates}
        print(
            f"comparison rule (reflector echo SNR > {SaliencyLabelConfig().min_reflector_snr:g}, from the "
            f"generator's truth): {_balance_text(refl_balance)}; the two rules agree on {agree.accuracy:.2f} "
            "of the pairs"
        )
        print(
            format_classifier_scores(refl_scores).replace(
                "against the test labels", "against the reflector-energy labels"
            )
        )
        refl_doc = {
            "class_balance": {
                k: {"n_pairs": b.n_pairs, "n_salient": b.n_salient} for k, b in refl_balance.items()
            },
            "agreement_with_odom_error_labels": agree.accuracy,
            "classifier": {v: {g: sc.as_row() for g, sc in x.items()} for v, x in refl_scores.items()},
        }
    print(f"({time.monotonic() - t0:.0f} s)")
    if args.json is not None:
        doc = {
            "table_one": table.as_rows(),
            "classifier": {v: {g: s.as_row() for g, s in sc.items()} for v, sc in scores.items()},
            "class_balance": {
                k: {"n_pairs": b.n_pairs, "n_salient": b.n_salient} for k, b in balance.items()
            },
            "odom_model": odom_id,
            "gates": {v: g.model_id for v, g in gates.items()},
            "thresholds": {v: g.threshold for v, g in gates.items()},
            "sequences": [sp.name for sp in pairs],
            "reflector_energy_rule": refl_doc,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
