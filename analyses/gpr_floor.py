"""Analysis: how much of the GPR odometry error no reader can remove (pairs with nothing under the track).

Run (from the repository root): ``python analyses/gpr_floor.py [--split val|test] [--weights W]``
(the benchmark split, generated into ``--data-dir`` when missing).

A B-scan pair can show the speed only through the echoes of reflectors the antenna passes (points,
pipes, rebar; planar interfaces look the same at every speed). The truth sidecar holds each trace's
noise-free reflector energy (counts^2 summed over its samples); per pair this script sums it over the
pair's k + W traces and divides by the white noise's variance (``noise_sigma_counts``^2): the SNR a
matched filter that knew the echoes' exact shape would reach on the whole block. Below
``--empty-snr`` (default 1: under one noise sigma even for that filter) the traces say nothing about
the speed, and no reader of the pair can do better than one constant per site. That gives floors,
per site and overall:

- **ungated RMSE floor**: the RMSE over all pairs of a reader that is exact on every other pair and
  reads the best constant (the mean of their labels, an oracle's choice) on the empty ones;
- **standstill on empty ground**: the share of standing pairs (truth < 1 cm) that are empty. A reader
  cannot tell those from moving empty pairs, so it either reads them as moving (standstill mean up)
  or reads every empty pair as 0 (the ungated floor becomes ``rmse_if_empty_read_0``).

It also prints the scale floor of the wave speed: a reader that converts with the site's mean wave speed
(`gpr_odom.focus.SITE_WAVE_SPEEDS_MPNS`) while the local one varies along the track is off in scale by
``sum d v_site / v_local / sum d - 1`` over a sequence (d the distance per trace): the mean |bias| per site.

With ``--weights`` (default: the shipped GPR-OdomNet) it also prints the network's RMSE on the pairs
that are not empty, moving ones only, beside the wheel encoder's on the same pairs: what is left
to the reader where the traces can say.

Last, on the pairs the HVS gate keeps (``--saliency-weights-dir``, default the shipped gate), the figures
``gpr-loc evaluate`` reports there, the slope on the moving ones and the mean |per-sequence scale bias|, for the
reader of the block's mean speed beside the network (and the network with each site's scale set on those pairs, an
oracle) and the wheel, and the scale bias's noise floor: an unbiased reader whose errors are independent with
sigma ``--sigma-cm`` per pair still has a per-sequence bias, the mean of its errors over the sequence's kept pairs
(`noise_bias_floor`); with a few dozen to a few hundred kept pairs per sequence that is not small.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gpr_common.errors import GprLocError

if TYPE_CHECKING:
    from gpr_sim.truth import Truth

SITES = ("gates_g", "nsh_b", "nsh_h")
STANDING_M = 0.01


def wave_speed_bias(truth: Truth, site_speed_mpns: float) -> float:
    """The scale bias of a reader that converts with ``site_speed_mpns`` over one sequence (the distance-weighted
    mean of site speed / local speed, less 1)."""
    d = np.abs(np.diff(truth.trace_abs_dist_m))
    v = truth.trace_wave_speed_mpns[1:]
    return float(np.sum(d * site_speed_mpns / v) / max(float(np.sum(d)), 1e-12) - 1.0)


def noise_bias_floor(true_m: np.ndarray, sequence: np.ndarray, sigma_m: float) -> float:
    """Mean over the sequences of E|b_s| for an unbiased reader with independent N(0, sigma_m^2) errors on each
    of the pairs with true distances ``true_m`` (N,) [m] of sequences ``sequence`` (N,): its per-sequence scale
    bias ``b_s = sum(e) / sum(|true|)`` is normal with sd ``sigma_m * sqrt(n_s) / sum(|true|)``, whose mean
    absolute value is sqrt(2 / pi) times that. Sequences whose true distances sum to 0 are left out."""
    t = np.abs(np.asarray(true_m, dtype=np.float64))
    seq = np.asarray(sequence)
    sds = [sigma_m * np.sqrt(np.sum(seq == s)) / np.sum(t[seq == s]) for s in np.unique(seq)
           if np.sum(t[seq == s]) > 0]
    return float(np.sqrt(2.0 / np.pi) * np.mean(sds)) if sds else float("nan")


def _say(line: str) -> None:
    print(line, file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    from gpr_eval.ideal import EMPTY_SNR

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--split", choices=("val", "test"), default="val", help="benchmark split (default val)")
    parser.add_argument("--weights", type=Path, default=None, help="GPR-OdomNet weights (default: the shipped)")
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"),
                        help="benchmark sequences, generated there when missing (default data/benchmark)")
    parser.add_argument("--empty-snr", type=float, default=EMPTY_SNR, help="matched-filter SNR of a pair's "
                        f"reflector echoes below which it counts as empty (default {EMPTY_SNR:g})")
    parser.add_argument("--saliency-weights-dir", type=Path, default=None, metavar="DIR",
                        help="folder of HVS-Net weights hvs.pt for the gate (default: the shipped)")
    parser.add_argument("--sigma-cm", type=float, default=2.0, help="per-pair error of the unbiased reader "
                        "whose scale bias on the kept pairs is the noise floor (default 2, the HVS-gated target)")
    args = parser.parse_args(argv)
    try:
        return _report(args)
    except GprLocError as exc:  # missing or bad weights, an unreadable sequence
        print(f"gpr_floor: {exc}", file=sys.stderr)
        return 2


def _report(args: argparse.Namespace) -> int:
    from gpr_eval.ideal import block_mean_m, pair_snr
    from gpr_eval.pipeline import ModelPaths, PipelineConfig
    from gpr_odom.focus import SITE_WAVE_SPEEDS_MPNS
    from gpr_odom.inference import OdomEstimator
    from gpr_saliency.inference import SaliencyGate
    from gpr_sim.benchmark import ensure_folders, load_benchmark
    from gpr_sim.truth import load_truth
    from gpr_training.odom.dataset import load_pairs

    rows: dict[str, list[np.ndarray]] = {}
    scale_floor: dict[str, list[float]] = {}
    gate = SaliencyGate.from_file(ModelPaths(saliency_dir=args.saliency_weights_dir).gate_path("hvs"),
                                  variant="hvs", threshold=PipelineConfig().saliency.threshold)
    entries = load_benchmark().select(split=args.split)
    readers = {site: OdomEstimator.from_file(args.weights, site=site) for site in sorted({e.site for e in entries})}
    for n, (entry, folder) in enumerate(zip(entries, ensure_folders(entries, args.data_dir, say=_say),
                                            strict=True)):
        sp, = load_pairs([folder])
        ok = sp.labels.valid
        z = load_truth(folder)
        snr = pair_snr(z, sp.t_prev_ns[ok], sp.t_curr_ns[ok], sp.windows.shape[2] // 2)
        mean_m = block_mean_m(z, sp.t_prev_ns[ok], sp.t_curr_ns[ok], sp.windows.shape[2] // 2)
        prev, curr = sp.windows[sp.prev_idx[ok]].astype(np.float32), sp.windows[sp.curr_idx[ok]].astype(np.float32)
        net, _ = readers[entry.site].estimate_batch(prev, curr)
        _, kept = gate.decide_batch(prev, curr)
        cols = (np.abs(sp.labels.dist_m[ok]), np.abs(sp.labels.wheel_m[ok]), net, snr, mean_m, kept,
                np.full(net.size, n))
        for key in (entry.site, "overall"):
            rows.setdefault(key, []).append(np.stack(cols))
        scale_floor.setdefault(entry.site, []).append(wave_speed_bias(z, SITE_WAVE_SPEEDS_MPNS[entry.site]))

    print(f"split {args.split}; empty: matched-filter SNR of the reflector echoes < {args.empty_snr:g}; "
          "distances per pair in cm")
    print(f"{'group':8s} {'pairs':>6s} {'empty':>6s} {'label sd':>8s} {'floor':>6s} {'floor@0':>7s} "
          f"{'still empty':>11s} | {'block mean':>10s} {'net':>6s} {'net/mean':>8s} {'wheel':>6s} {'net all':>7s}")
    for key in (*SITES, "overall"):
        if key not in rows:
            continue
        truth, wheel, net, snr, mean_m, _, _ = np.concatenate(rows[key], axis=1)
        empty = snr < args.empty_snr
        # per site the best constant on its empty pairs (overall: each site's own)
        floor_sse = floor0_sse = 0.0
        for site in SITES if key == "overall" else (key,):
            site_rows = rows.get(site, [])
            if not site_rows:
                continue
            t_s, _, _, s_s, *_ = np.concatenate(site_rows, axis=1)
            e_s = t_s[s_s < args.empty_snr]
            floor_sse += float(np.sum((e_s - e_s.mean()) ** 2)) if e_s.size else 0.0
            floor0_sse += float(np.sum(e_s**2))
        still = truth < STANDING_M
        readable = ~empty & ~still
        rmse = lambda a, b: 100 * float(np.sqrt(np.mean((a - b) ** 2)))  # noqa: E731
        sd = 100 * truth[empty].std() if empty.any() else 0.0
        print(f"{key:8s} {truth.size:6d} {100 * empty.mean():5.1f}% {sd:8.2f} "
              f"{100 * np.sqrt(floor_sse / truth.size):6.2f} {100 * np.sqrt(floor0_sse / truth.size):7.2f} "
              f"{100 * np.mean(empty[still]):10.1f}% | {rmse(mean_m[readable], truth[readable]):10.2f} "
              f"{rmse(net[readable], truth[readable]):6.2f} {rmse(net[readable], mean_m[readable]):8.2f} "
              f"{rmse(wheel[readable], truth[readable]):6.2f} {rmse(net, truth):7.2f}")
    print("scale floor of the wave speed, mean |per-sequence bias| [%]: "
          + ", ".join(f"{site} {100 * np.mean(np.abs(b)):.2f}" for site, b in scale_floor.items()))
    _print_kept(rows, args.sigma_cm)
    return 0


def _print_kept(rows: dict[str, list[np.ndarray]], sigma_cm: float) -> None:
    """The table on the pairs the HVS gate keeps: per group, the slope on the moving ones and the mean
    |per-sequence scale bias| of the block-mean reader, the network, the network with each site's scale set on
    these very pairs (an oracle: what no calibration of a site's scale can beat) and the wheel, and the noise
    floors."""
    from gpr_eval.report import MOVING_M, reading_slope  # moving: as `gpr-loc evaluate` counts it
    from gpr_training.odom.metrics import displacement_metrics

    oracle: dict[str, list[float]] = {"overall": []}  # per-sequence biases of the network, each site's scale exact
    for site in SITES:
        if site in rows:
            truth, _, net, _, _, kept, seq = np.concatenate(rows[site], axis=1)
            kept = kept.astype(bool)
            scaled = net * np.sum(truth[kept]) / max(float(np.sum(net[kept])), 1e-12)
            oracle[site] = list(displacement_metrics(scaled, truth, seq, mask=kept).bias_by_sequence.values())
            oracle["overall"] += oracle[site]

    print(f"\non the pairs the HVS gate keeps: slope on the moving ones (truth >= {100 * MOVING_M:g} cm) and mean "
          "|per-sequence scale bias| [%]; noise floor: that bias for an unbiased reader with independent errors of "
          f"{sigma_cm:g} cm per pair / of the network's RMSE there")
    print(f"{'group':8s} {'kept':>5s} {'per seq':>7s} | {'slope: block mean':>17s} {'net':>5s} | "
          f"{'bias: block mean':>16s} {'net':>5s} {'oracle scale':>12s} {'wheel':>5s} | "
          f"{'noise floor':>11s} {'@ net':>5s} {'net cm':>6s}")
    for key in (*SITES, "overall"):
        if key not in rows:
            continue
        truth, wheel, net, _, mean_m, kept, seq = np.concatenate(rows[key], axis=1)
        kept = kept.astype(bool)
        if not kept.any():
            continue
        moving = kept & (truth >= MOVING_M)
        b_mean, b_net, b_wheel = (100 * displacement_metrics(est, truth, seq, mask=kept).mean_abs_bias
                                  for est in (mean_m, net, wheel))
        net_sigma = float(np.sqrt(np.mean((net[kept] - truth[kept]) ** 2)))
        floor, floor_net = (100 * noise_bias_floor(truth[kept], seq[kept], sigma) for sigma in (sigma_cm / 100,
                                                                                            net_sigma))
        per_seq = kept.sum() / np.unique(seq[kept]).size
        print(f"{key:8s} {int(kept.sum()):5d} {per_seq:7.0f} | {reading_slope(mean_m[moving], truth[moving]):17.3f} "
              f"{reading_slope(net[moving], truth[moving]):5.3f} | {b_mean:16.2f} {b_net:5.2f} "
              f"{100 * np.mean(np.abs(oracle[key])):12.2f} {b_wheel:5.2f} | "
              f"{floor:11.2f} {floor_net:5.2f} {100 * net_sigma:6.2f}")


if __name__ == "__main__":
    sys.exit(main())
