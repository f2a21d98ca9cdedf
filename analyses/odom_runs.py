"""Analysis: two training runs of GPR-OdomNet read through one gate: what is the run's and what the subsurface's.

Run (from the repository root):

    python analyses/odom_runs.py --weights A B [--split val] [--saliency-weights-dir D]

A and B are two weights of one recipe (say the shipped ones and `gpr-loc train odom --seed 1 --out B`). Both read
every labelled pair of the benchmark split's sequences (generated into --data-dir when missing), and one HVS gate
(the shipped, or D's hvs.pt) picks the salient pairs for both, so the figures differ by the reader only. Printed,
per site: each sequence's scale bias on the salient pairs for A and for B and the correlation of the two over the
site's sequences (near 1: the bias belongs to the subsurface, and no second run averages it away; near 0: to the
run); then, for A, B and the mean of their readings, Table I over all pairs and HVS-gated, the slope on the salient
moving pairs and the mean |per-sequence scale bias| on the salient pairs, as `gpr-loc evaluate` computes them.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from gpr_common.errors import GprLocError


def run_agreement(bias_a: dict[str, float], bias_b: dict[str, float]) -> float:
    """Pearson correlation of two readers' per-sequence scale biases over the sequences both have (NaN for fewer
    than 3 sequences, or where either does not vary)."""
    names = sorted(set(bias_a) & set(bias_b))
    a = np.array([bias_a[n] for n in names], dtype=np.float64)
    b = np.array([bias_b[n] for n in names], dtype=np.float64)
    if a.size < 3 or a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python analyses/odom_runs.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--weights", type=Path, nargs=2, required=True, metavar=("A", "B"),
                        help="two GPR-OdomNet weights files")
    parser.add_argument("--split", choices=("val", "test"), default="val", help="benchmark split (default val)")
    parser.add_argument("--saliency-weights-dir", type=Path, default=None, metavar="DIR",
                        help="folder of HVS-Net weights hvs.pt for the gate of both (default: the shipped)")
    parser.add_argument("--benchmark", type=Path, default=Path("tools/gpr_sim/benchmark.yaml"), metavar="FILE",
                        help="benchmark definition (default tools/gpr_sim/benchmark.yaml)")
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"), metavar="DIR",
                        help="where the split's sequences are (default data/benchmark)")
    args = parser.parse_args(argv)
    try:
        return _report(args)
    except GprLocError as exc:  # missing or bad weights, an unreadable sequence
        print(f"odom_runs: {exc}", file=sys.stderr)
        return 2


def _report(args: argparse.Namespace) -> int:
    from gpr_eval.config import EvalConfig
    from gpr_eval.errors import ModelsError
    from gpr_eval.pipeline import ModelPaths, PipelineConfig, prepare_sequence
    from gpr_eval.report import reader_summary_lines
    from gpr_odom.inference import OdomEstimator
    from gpr_sim.benchmark import ensure_folders, load_benchmark
    from gpr_training.odom.metrics import displacement_metrics

    path_a, path_b = args.weights
    for path in args.weights:
        if not path.is_file():
            raise ModelsError(f"{path}: GPR-OdomNet weights not found")
    paths = ModelPaths(odom=path_a, saliency_dir=args.saliency_weights_dir)
    if "hvs" not in paths.available()[1]:
        raise ModelsError(f"{paths.gate_path('hvs')}: HVS-Net weights not found (--saliency-weights-dir)")
    config = PipelineConfig(eval=EvalConfig(model_based_reader=False, references=False))
    entries = load_benchmark(args.benchmark).select(split=args.split)
    folders = ensure_folders(entries, args.data_dir, say=lambda line: print(line, file=sys.stderr))
    readers_b = {site: OdomEstimator.from_file(path_b, site=site) for site in sorted({e.site for e in entries})}
    readers: dict[str, list[SimpleNamespace]] = {"A": [], "B": [], "mean": []}
    for i, folder in enumerate(folders, 1):
        prepared = prepare_sequence(folder, config, paths, variants=("hvs",))
        dist_b, _ = readers_b[prepared.site].estimate_batch(np.stack([b.prev for b in prepared.bscan]),
                                                            np.stack([b.curr for b in prepared.bscan]))
        dist_a = prepared.pairs.dist_m
        for key, dist in (("A", dist_a), ("B", dist_b), ("mean", 0.5 * (dist_a + dist_b))):
            readers[key].append(SimpleNamespace(name=prepared.name, site=prepared.site,
                                                pairs=dataclasses.replace(prepared.pairs, dist_m=dist)))
        print(f"[{i}/{len(folders)}] {prepared.name}", file=sys.stderr)

    print(f"A {path_a}, B {path_b}; {len(folders)} {args.split} sequences, one HVS gate for both")
    print("scale bias on the salient pairs per sequence [%], A then B, and their correlation over the site's sequences")
    by_reader = {}
    for key in ("A", "B"):
        per_seq = {}
        for r in readers[key]:
            mask = r.pairs.valid & r.pairs.salient["hvs"]
            per_seq[r.name] = displacement_metrics(r.pairs.signed_m, r.pairs.true_m, np.full(len(r.pairs), r.name),
                                                   mask=mask).bias_by_sequence.get(r.name, float("nan"))
        by_reader[key] = per_seq
    for site in sorted({r.site for r in readers["A"]}):
        names = [r.name for r in readers["A"] if r.site == site]
        a = {n: by_reader["A"][n] for n in names}
        b = {n: by_reader["B"][n] for n in names}
        print(f"  {site:8s} A {' '.join(f'{100 * a[n]:+6.2f}' for n in names)}")
        print(f"  {'':8s} B {' '.join(f'{100 * b[n]:+6.2f}' for n in names)}   correlation {run_agreement(a, b):+.2f}")
    print("cm per pair, slope on the salient moving pairs, mean |scale bias| % on the salient pairs (the wheel's)")
    for key, results in readers.items():
        print(key)
        print("\n".join(reader_summary_lines(results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
