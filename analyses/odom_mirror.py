"""Analysis: GPR-OdomNet's reading of each pair as recorded, of its mirror image, and the mean of the two (and of
the pair added to its mirror image, the training's superposition, as a third view).

Run (from the repository root):

    python analyses/odom_mirror.py [--split val] [--weights FILE] [--saliency-weights-dir DIR]

A pair shows distance, not direction: its block reversed along the track (both windows reversed, and swapped) is
the same ground passed backwards, the same distance. A network trained with the time-reversal augmentation should
read both alike; where it does not, the mean of the two readings is a free ensemble
(`ModelConfig.mirror_average`, which shipped weights use in eval mode). This script reads every labelled pair of
the benchmark split's sequences (generated into --data-dir when missing) both ways with the weights' own scales
and prints, per site and overall, for each reading: Table I's RMSE over all pairs and over the pairs the HVS
gate keeps, the slope on the salient moving pairs and GPR's mean |per-sequence scale bias| on the salient pairs
(the wheel encoder's beside it), as `gpr-loc evaluate` computes them. The mirror is read whatever the weights'
``mirror_average`` says; "mean" is what weights with it on give. "superposed" reads the pair added to its mirror image
(`TrainConfig.superpose_prob`'s augmentation: twice the echoes, the same distance), and "mean of three" averages it
with the other two: a third view at test time.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from gpr_common.errors import GprLocError

READINGS = ("as recorded", "mirrored", "mean", "superposed", "mean of three")


def mirror_readings(model, prev: np.ndarray, curr: np.ndarray, site_index: int) -> dict[str, np.ndarray]:  # noqa: ANN001
    """Unsigned distances (N,) [m] of pairs ``prev``, ``curr`` (N, R, W) by a `GprOdomNet` (eval mode, one
    reading each: its ``mirror_average`` is not used), each clipped at 0 as `OdomEstimator` does: as recorded, of
    the mirror image (``curr`` and ``prev`` reversed along the track, in that order), and their mean (as the model
    with ``mirror_average`` gives it), of the pair plus its mirror image (superposed), and the mean of those three."""
    import torch

    from gpr_common.nn import mirror_pair
    from gpr_odom.model import GprOdomNet

    single = GprOdomNet(model.cfg.replace(mirror_average=False))
    single.load_state_dict(model.state_dict())
    single = single.fused()
    p, c = torch.from_numpy(np.ascontiguousarray(prev)), torch.from_numpy(np.ascontiguousarray(curr))
    site = torch.full((p.shape[0],), site_index, dtype=torch.long)
    with torch.inference_mode():
        m_p, m_c = mirror_pair(p, c)
        out = {"as recorded": single(p, c, site), "mirrored": single(m_p, m_c, site),
               "superposed": single(p + m_p, c + m_c, site)}
    out["mean"] = 0.5 * (out["as recorded"] + out["mirrored"])
    out["mean of three"] = (out["as recorded"] + out["mirrored"] + out["superposed"]) / 3.0
    return {k: np.maximum(v.numpy().astype(np.float64), 0.0) for k, v in out.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python analyses/odom_mirror.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--split", choices=("val", "test"), default="val", help="benchmark split (default val)")
    parser.add_argument("--weights", type=Path, default=None, metavar="FILE",
                        help="GPR-OdomNet weights (default: the shipped)")
    parser.add_argument("--saliency-weights-dir", type=Path, default=None, metavar="DIR",
                        help="folder of HVS-Net weights VARIANT.pt for the gate (default: the shipped)")
    parser.add_argument("--benchmark", type=Path, default=Path("tools/gpr_sim/benchmark.yaml"), metavar="FILE",
                        help="benchmark definition (default tools/gpr_sim/benchmark.yaml)")
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"), metavar="DIR",
                        help="where the split's sequences are (default data/benchmark)")
    args = parser.parse_args(argv)
    try:
        return _report(args)
    except GprLocError as exc:  # missing or bad weights, an unreadable sequence
        print(f"odom_mirror: {exc}", file=sys.stderr)
        return 2


def _report(args: argparse.Namespace) -> int:
    from gpr_eval.config import EvalConfig
    from gpr_eval.errors import ModelsError
    from gpr_eval.pipeline import ModelPaths, PipelineConfig, prepare_sequence
    from gpr_eval.report import reader_summary_lines
    from gpr_odom.weights import load_weights
    from gpr_sim.benchmark import ensure_folders, load_benchmark

    loaded = load_weights(args.weights)
    paths = ModelPaths(odom=args.weights, saliency_dir=args.saliency_weights_dir)
    if "hvs" not in paths.available()[1]:
        raise ModelsError(f"{paths.gate_path('hvs')}: HVS-Net weights not found (--saliency-weights-dir)")
    config = PipelineConfig(eval=EvalConfig(model_based_reader=False, references=False))
    folders = ensure_folders(load_benchmark(args.benchmark).select(split=args.split), args.data_dir,
                             say=lambda line: print(line, file=sys.stderr))
    sequences = []
    for i, folder in enumerate(folders, 1):
        prepared = prepare_sequence(folder, config, paths, variants=("hvs",), odometry=False)
        prev = np.stack([b.prev for b in prepared.bscan])
        curr = np.stack([b.curr for b in prepared.bscan])
        read = mirror_readings(loaded.model, prev, curr, loaded.model.site_index(prepared.site))
        sequences.append((prepared, read))
        print(f"[{i}/{len(folders)}] {prepared.name}", file=sys.stderr)
    print(f"{loaded.path} (mirror_average {str(loaded.model.cfg.mirror_average).lower()}), {len(folders)} "
          f"{args.split} sequences; cm per pair, slope on the salient moving pairs, mean |scale bias| % on the "
          "salient pairs (the wheel's)")
    for reading in READINGS:
        results = [SimpleNamespace(name=p.name, site=p.site, pairs=dataclasses.replace(p.pairs, dist_m=r[reading]))
                   for p, r in sequences]
        print(reading)
        print("\n".join(reader_summary_lines(results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
