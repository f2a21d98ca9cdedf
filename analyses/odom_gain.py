"""Analysis: does GPR-OdomNet read the speed, or its prior? Its response to the same ground passed faster or slower.

Run (from the repository root; the benchmark's test split in ``--data-dir``, generated there when missing):

    python analyses/odom_gain.py [--weights FILE] [--factors 0.7 1.4]

Every test pair is cut again from its sequence's trace stream (`gpr_training.odom.dataset.SequencePairs.recut`, the
training sampler's resampling, with its noise top-up), centred on the same place, with the traces resampled
along the track by each speed factor: the same ground, seen ``factor`` times faster, its label the track
distance between the resampled window stamps. Factor 1 reproduces the node's pair (checked). Per site it
prints the mean true and estimated distance per pair at each factor, and the gain: the change of the
estimate over the change of the truth between the lowest and highest factor, per pair (1: a reader of
the speed; 0: a reader of its prior), median and quartiles over the moving pairs (true distance above
10 cm) whose resampled spans stay inside their segment; and the native slope: the least-squares slope of
the estimate on the truth over the node's own pairs (factor 1), which measures the same without resampling.

A gain below 1 makes the per-sequence scale bias depend on the sequence's speed: with estimates
``a + b * true`` scaled so that the validation sequences add up, a sequence whose mean distance per pair
is ``mu`` against the validation's ``mu_val`` is biased by about ``(1 - b) (mu_val / mu - 1)``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

SITES = ("gates_g", "nsh_b", "nsh_h")
MOVING_M = 0.10
"""Pairs whose true distance is above this [m] enter the gain."""


def pair_gains(true_m: np.ndarray, est_m: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Per pair kept by ``ok`` (N,): the change of the estimate over the change of the truth between the lowest and
    the highest speed factor; ``true_m`` and ``est_m`` (F, N) [m], the factors in increasing order (1: a reader of
    the speed, 0: a reader of its prior)."""
    return (est_m[-1] - est_m[0])[ok] / (true_m[-1] - true_m[0])[ok]


def native_slope(true_m: np.ndarray, est_m: np.ndarray) -> float:
    """The least-squares slope of the estimate (N,) on the truth (N,)."""
    return float(np.polyfit(true_m, est_m, 1)[0])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--weights", type=Path, default=None, help="GPR-OdomNet weights (default: the shipped ones)")
    p.add_argument("--data-dir", type=Path, default=Path("data/benchmark"),
                   help="benchmark sequences, generated there when missing (default data/benchmark)")
    p.add_argument("--factors", type=float, nargs=2, default=(0.7, 1.4), metavar=("LOW", "HIGH"),
                   help="speed factors around 1 (default 0.7 1.4)")
    args = p.parse_args(argv)

    from gpr_odom.inference import OdomEstimator
    from gpr_preproc.config import PreprocConfig
    from gpr_sim.benchmark import ensure_folders, load_benchmark
    from gpr_training.odom.dataset import load_pairs

    folders = ensure_folders(load_benchmark().select(split="test"), args.data_dir,
                             say=lambda line: print(line, file=sys.stderr))
    factors = (args.factors[0], 1.0, args.factors[1])
    pc = PreprocConfig()
    rng = np.random.default_rng(0)
    rows: dict[str, list[np.ndarray]] = {s: [] for s in SITES}
    gains: dict[str, list[np.ndarray]] = {s: [] for s in SITES}
    native: dict[str, list[np.ndarray]] = {s: [] for s in SITES}
    for sp in load_pairs(folders, progress=True):
        est = OdomEstimator.from_file(args.weights, site=sp.site, num_threads=1)
        cut = [sp.recut(f, window_traces=pc.window_traces, step_traces=pc.pair_step_traces,
                        rng=rng if f != 1.0 else None) for f in factors]
        node_prev = sp.windows[sp.prev_idx].astype(np.float32)
        if np.abs(cut[1][0] - node_prev).max() > 0.01:  # float16 storage of the node's windows
            sys.exit(f"{sp.name}: factor 1 does not reproduce the pairs")
        d = np.array([c[2] for c in cut])  # (F, N)
        e = np.array([est.estimate_batch(c[0], c[1])[0] for c in cut])
        ok = np.logical_and.reduce([c[3] for c in cut]) & sp.labels.valid & (np.abs(sp.labels.dist_m) > MOVING_M)
        rows[sp.site].append(np.concatenate([d[:, ok], e[:, ok]]))
        gains[sp.site].append(pair_gains(d, e, ok))
        moving = sp.labels.valid & (np.abs(sp.labels.dist_m) > MOVING_M)
        native[sp.site].append(np.stack([d[1][moving], e[1][moving]]))
    print(f"\n{'site':8s} {'pairs':>6s} " + " ".join(f"{'f=' + format(f, 'g') + ' true/est':>16s}" for f in factors)
          + f" {'gain median':>12s} {'q25':>6s} {'q75':>6s} {'native slope':>13s}   [m per pair]")
    for site in SITES:
        if not rows[site]:
            continue
        m = np.concatenate(rows[site], axis=1).mean(axis=1)
        g = np.concatenate(gains[site])
        cells = " ".join(f"{m[i]:7.3f} / {m[i + 3]:6.3f}" for i in range(3))
        true, est = np.concatenate(native[site], axis=1)
        slope = native_slope(true, est)
        print(f"{site:8s} {g.size:6d} {cells} {np.median(g):12.2f} {np.quantile(g, 0.25):6.2f} "
              f"{np.quantile(g, 0.75):6.2f} {slope:13.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
