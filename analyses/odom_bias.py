"""Analysis: where GPR-OdomNet's per-sequence scale bias comes from, and whether a data change cures it.

Run (from the repository root):

    python analyses/odom_bias.py [--weights FILE [FILE ...]]
    python analyses/odom_bias.py --train-extra 12 --recipe shipped --out /tmp/odom_b.pt

Without ``--train-extra`` it evaluates ``--weights`` (default: the shipped GPR-OdomNet) on the public
test split and prints, per sequence: the scale bias (sum estimated / sum true - 1, in %) on the pairs
the shipped HVS gate keeps, on all pairs, and the wheel encoder's over the gate's pairs; the mean true
and estimated distance per pair; the bias on the pairs whose reflector SNR (from the generator's truth
sidecar) is in the top 50 / 25 / 10 %; the bias on the pairs the gate keeps at ``--threshold``; and
RMSE and bias on the constant-speed pairs, those whose label (the track distance between the window
centres) is within 1 cm of the mean distance per k traces over the pair's whole k + W-trace span;
and the wave-speed floor on the kept pairs: the bias of an ideal reader of the hyperbolas, which sees
the speed relative to the local wave speed (truth sidecar) and converts it with the site's mean, i.e.
sum(true * mean / local) / sum(true) - 1 (what no GPR odometry can remove);
and the noise share of the kept pairs' bias: the expected |bias| that the per-pair scatter alone
gives, once each sequence's own bias is taken out (block sums of 16 consecutive kept pairs, so that
the errors of overlapping windows count together; sqrt(2 / pi) times the standard deviation);
and the share of the kept pairs' bias that comes from standing pairs (true distance below 3 cm per
k traces: a standing cart shows the same flat picture as a moving one over featureless ground).
Then per site the mean |bias| and RMSE, how many kept moving windows are, by energy, mostly noise
once their mean trace is removed (`roughness`; the network scales every window to unit RMS), and the
slope of the estimate on the truth over the moving pairs: all, kept by the gate, not kept, and the top
quartile by reflector SNR (below 1, the network shrinks towards its prior and a sequence's bias follows
its speed).

The test split is preprocessed and gated once; with several ``--weights`` each gets these tables,
and then one table compares them: mean |bias| per site as estimated and with the standing pairs read
exactly, the mean of their estimates (an ensemble), and the mean pairwise correlation of their
per-sequence biases (near 1: the error belongs to the sequences' ground, not to one training run).

With ``--train-extra N`` it first generates N more 80 s training sequences per site (seeds 200..,
never a benchmark seed; N = 0: none, the data of `gpr-loc train odom`) into ``--extra-dir``, trains on them
plus the benchmark's training split
(the benchmark's validation sequences stay the validation sequences) with the current recipe
(`TrainConfig` defaults) or the shipped weights' (``--recipe shipped``: depth_pool 2, no mean-trace
removal, fixed pairs, no speed augmentation, EMA or scale calibration), writes ``--out`` and
evaluates it. Analysis only: the shipped weights come from ``gpr-loc train odom``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

SITES = ("gates_g", "nsh_b", "nsh_h")
NOISE_ROUGHNESS = 2.0 * (1.0 - np.exp(-0.25))
"""`roughness` of white noise after a Gaussian of sigma 1 trace: 2 (1 - lag-1 autocorrelation exp(-1/4))."""
MOVING_M = 0.10
"""Pairs whose true distance is above this [m] enter the slope of the estimate on the truth."""
STANDING_M = 0.03
"""Pairs whose true distance is below this [m per k traces] count as standing (the cart stops)."""
SHIPPED_RECIPE = {"pairs_per_epoch": 0, "speed_factor_min": 1.0, "speed_factor_max": 1.0, "ema_decay": 0.0,
                  "calibrate_scale": False, "epochs": 10, "patience": 4}


def _bias_pct(est: np.ndarray, true: np.ndarray) -> float:
    return 100.0 * (est.sum() / true.sum() - 1.0) if est.size else float("nan")


def _noise_bias_pct(est: np.ndarray, true: np.ndarray, block: int = 16) -> float:
    """Expected |bias| [%] from the scatter of est (N,) about (1 + the sequence's bias) * true (N,),
    in time order: the variance of the sum from the sums of blocks of ``block`` pairs."""
    n = est.size // block
    if n < 2:
        return float("nan")
    resid = est - true * est.sum() / true.sum()
    sums = resid[: n * block].reshape(n, block).sum(axis=1)
    sigma = np.sqrt(sums.var(ddof=1) * est.size / block) / true.sum()
    return 100.0 * np.sqrt(2.0 / np.pi) * sigma


def _with_overrides(base, items: list[str], flag: str):  # noqa: ANN001, ANN202 - a gpr_common Config
    """``base`` (a config) with the ``FIELD=VALUE`` items (values read as YAML) of ``flag`` applied."""
    given = {k: yaml.safe_load(v) for k, v in (kv.split("=", 1) for kv in items)}
    return type(base).from_mapping({**base.to_mapping(), **given}, source=flag)


def _say(line: str) -> None:
    print(line, file=sys.stderr)


def train_with_extra(args: argparse.Namespace) -> Path:
    from gpr_odom.config import ModelConfig
    from gpr_odom.weights import save_weights
    from gpr_preproc.config import PreprocConfig
    from gpr_sim.benchmark import BenchmarkSequence, ensure_folders, load_benchmark
    from gpr_training.odom.config import LabelConfig, TrainConfig
    from gpr_training.odom.dataset import load_pairs
    from gpr_training.odom.train import assemble, train_odomnet
    from gpr_training.splits import validation_sequences

    folders = []
    for site in SITES:
        extra = [BenchmarkSequence(site, 200 + i, 80.0, "train") for i in range(args.train_extra)]
        # the extra ones first: the benchmark's last sequences per site stay the validation ones
        folders += ensure_folders(extra, args.extra_dir, say=_say)
        folders += ensure_folders(load_benchmark().select(split="train", site=site), args.data_dir, say=_say)
    shipped = args.recipe == "shipped"
    train_base = TrainConfig(time_budget_s=args.time_budget, **(SHIPPED_RECIPE if shipped else {}))
    tcfg = _with_overrides(train_base, args.set, "--set")
    model_base = ModelConfig(depth_pool=2, remove_mean_trace=False) if shipped else ModelConfig()
    mcfg = _with_overrides(model_base, args.model_set, "--model-set")
    lcfg, pcfg = LabelConfig(), PreprocConfig()
    pairs = load_pairs(folders, labels=lcfg, progress=True)
    val = validation_sequences([p.name for p in pairs], [p.site for p in pairs], tcfg.val_sequences)
    ts = assemble(pairs, sites=mcfg.sites, val_fraction=tcfg.val_fraction, window_traces=pcfg.window_traces,
                  pair_step_traces=pcfg.pair_step_traces, val_sequences=val)
    print(f"{len(folders)} training sequences, {len(ts)} labelled pairs", flush=True)
    result = train_odomnet(ts, model_cfg=mcfg, train_cfg=tcfg, progress=True,
                           log_path=args.out.with_suffix(".log.jsonl"))
    manifest = {
        "preproc_config": pcfg.to_mapping(), "label_config": lcfg.to_mapping(), "train_config": tcfg.to_mapping(),
        "data": {"source": f"benchmark train split + {args.train_extra} extra seeds per site", "seeds": None,
                 "sequences": [n for n in ts.names if n not in val], "validation_sequences": list(val)},
        "metrics": result.metrics, "history": result.history,
        "variance_model": {k: v.to_list() for k, v in result.variance_model.items()},
    }
    save_weights(args.out, result.model, manifest)
    m = result.metrics
    print(f"best epoch {m['best_epoch']} of {m['epochs_run']} ({m['stop_reason']}), validation RMSE "
          f"{m['val_rmse_m'] * 100:.2f} cm; wrote {args.out}")
    return args.out


def _span_step_m(prepared, t_prev_ns: np.ndarray, t_curr_ns: np.ndarray) -> np.ndarray:  # noqa: ANN001
    """Mean track distance per k traces (N,) over each pair's whole span of k + W traces."""
    from gpr_preproc.config import PreprocConfig
    from gpr_training.odom.config import LabelConfig
    from gpr_training.odom.dataset import cumulative_arc_m

    pcfg = PreprocConfig()
    steps = pcfg.window_traces / pcfg.pair_step_traces + 1
    t_grid, arc = cumulative_arc_m(prepared.gt_t_ns, prepared.gt_p_m, LabelConfig())
    mid = (t_prev_ns + t_curr_ns) / 2.0
    half = (t_curr_ns - t_prev_ns) * steps / 2.0
    return (np.interp(mid + half, t_grid, arc) - np.interp(mid - half, t_grid, arc)) / steps


@dataclass(frozen=True)
class TestSequence:
    """One test sequence, preprocessed and gated once (the gate does not depend on the odometry weights).

    Arrays (P,) per pair: ``true`` and ``wheel`` unsigned distances [m], ``ok`` labelled, ``kept`` by the
    shipped HVS gate, ``above`` the gate's score >= the stricter threshold, ``const`` constant-speed pairs,
    ``snr`` reflector SNR (truth sidecar; NaN without one), ``v_local`` local wave speed [m/ns],
    ``rough`` the along-track roughness of the current window (`roughness`); ``prev``/``curr``
    (P, R, W) the windows.
    """

    name: str
    site: str
    prev: np.ndarray
    curr: np.ndarray
    true: np.ndarray
    wheel: np.ndarray
    ok: np.ndarray
    kept: np.ndarray
    above: np.ndarray
    const: np.ndarray
    snr: np.ndarray
    v_local: np.ndarray
    v_mean: float
    rough: np.ndarray

    @property
    def standing(self) -> np.ndarray:
        """(P,) pairs whose true distance is below `STANDING_M`: the cart stands."""
        return self.true < STANDING_M


def roughness(windows: np.ndarray) -> np.ndarray:
    """Along-track roughness (P,) of windows (P, R, W): the mean square of the differences between
    neighbouring traces over the mean square, once each window's mean trace is removed. Noise alone
    (white, then the chain's 1-trace Gaussian) gives `NOISE_ROUGHNESS`, what a standing cart shows;
    echoes that change smoothly from trace to trace (hyperbolas at walking speed) give less."""
    r = windows.astype(np.float32) - windows.mean(axis=-1, keepdims=True, dtype=np.float32)
    return (np.diff(r, axis=-1) ** 2).mean(axis=(1, 2)) / np.maximum((r**2).mean(axis=(1, 2)), 1e-12)


def load_test_split(data_dir: Path, threshold: float) -> list[TestSequence]:
    from gpr_eval.pipeline import ModelPaths, prepare_sequence
    from gpr_preproc.config import PreprocConfig
    from gpr_sim.benchmark import ensure_folders, load_benchmark
    from gpr_sim.truth import load_truth, truth_path
    from gpr_training.saliency.labels import reflector_snr

    out = []
    entries = load_benchmark().select(split="test")
    for entry, folder in zip(entries, ensure_folders(entries, data_dir, say=_say), strict=True):
        prepared = prepare_sequence(folder, paths=ModelPaths(), variants=("hvs",))
        t = prepared.pairs
        ok = t.valid & np.isfinite(t.true_m)
        true = np.abs(t.true_m)
        n = true.size
        snr, v_local, v_mean = np.full(n, np.nan), np.full(n, np.nan), float("nan")
        if truth_path(folder).is_file():
            tr = load_truth(folder)
            v_local = np.interp((t.t_prev_ns + t.t_curr_ns) / 2.0, tr.trace_t_ns, tr.trace_wave_speed_mpns)
            v_mean = float(tr.wave_speed_mean_mpns)
            snr = reflector_snr(tr.trace_t_ns, tr.trace_reflector_energy, t.t_prev_ns, t.t_curr_ns,
                                noise_sigma_counts=float(tr.noise_sigma_counts), samples_per_trace=201,
                                window_traces=PreprocConfig().window_traces)
        curr = np.stack([b.curr for b in prepared.bscan])
        out.append(TestSequence(
            name=f"{entry.site}_{entry.seed}", site=entry.site,
            prev=np.stack([b.prev for b in prepared.bscan]), curr=curr,
            true=true, wheel=np.abs(t.wheel_m), ok=ok, kept=ok & t.salient["hvs"],
            above=ok & (t.scores["hvs"] >= threshold),
            const=ok & (np.abs(true - _span_step_m(prepared, t.t_prev_ns, t.t_curr_ns)) < 0.01),
            snr=snr, v_local=v_local, v_mean=v_mean, rough=roughness(curr)))
    return out


def estimates(weights: Path | None, split: list[TestSequence]) -> dict[str, np.ndarray]:
    """GPR-OdomNet's distances (P,) per test sequence, with the sequence's site scale."""
    from gpr_odom.inference import OdomEstimator

    return {seq.name: OdomEstimator.from_file(weights, site=seq.site, num_threads=1)
            .estimate_batch(seq.prev, seq.curr)[0] for seq in split}


def evaluate(split: list[TestSequence], est_by_seq: dict[str, np.ndarray], threshold: float) -> None:
    """Print the per-sequence and per-site tables of one model."""
    keys = ("sal", "all", "wheel", "se", "se_sal", "thr", "floor", "noise", "standing")
    per_site: dict[str, dict[str, list]] = {s: {k: [] for k in keys} for s in SITES}
    print(f"{'sequence':12s} {'bias kept':>9s} {'all':>6s} {'wheel':>6s} {'true/pair':>9s} {'est/pair':>8s} "
          f"{'top50 snr':>9s} {'top25':>6s} {'top10':>6s} {f'gate>={threshold:g}':>9s} "
          f"{'const-speed n, RMSE, bias':>26s} {'floor':>6s} {'noise':>6s} {'standing':>8s}  [%, m, cm]")
    for seq in split:
        est, true, ok, kept, const = est_by_seq[seq.name], seq.true, seq.ok, seq.kept, seq.const
        tops, floor = [], float("nan")
        if np.isfinite(seq.v_mean):
            floor = _bias_pct(true[kept] * seq.v_mean / seq.v_local[kept], true[kept])
            for q in (0.5, 0.75, 0.9):
                top = ok & np.isfinite(seq.snr) & (seq.snr >= np.nanquantile(seq.snr[ok], q))
                tops.append(_bias_pct(est[top], true[top]))
        const_rmse_cm = 100 * np.sqrt(np.mean((est[const] - true[const]) ** 2)) if const.any() else float("nan")
        standing = kept & seq.standing
        row = per_site[seq.site]
        row["thr"].append(_bias_pct(est[seq.above], true[seq.above]))
        row["floor"].append(floor)
        row["noise"].append(_noise_bias_pct(est[kept], true[kept]))
        row["sal"].append(_bias_pct(est[kept], true[kept]))
        row["all"].append(_bias_pct(est[ok], true[ok]))
        row["wheel"].append(_bias_pct(seq.wheel[kept], true[kept]))
        row["standing"].append(100.0 * (est[standing] - true[standing]).sum() / true[kept].sum())
        row["se"] += list((est[ok] - true[ok]) ** 2)
        row["se_sal"] += list((est[kept] - true[kept]) ** 2)
        print(f"{seq.name:12s} {row['sal'][-1]:+9.1f} {row['all'][-1]:+6.1f} "
              f"{row['wheel'][-1]:+6.1f} {true[ok].mean():9.3f} {est[ok].mean():8.3f} "
              + " ".join(f"{x:+6.1f}" for x in tops)
              + f" {row['thr'][-1]:+9.1f} {int(const.sum()):12d} {const_rmse_cm:6.2f} "
              f"{_bias_pct(est[const], true[const]):+6.1f} {floor:+6.2f} {row['noise'][-1]:6.2f} "
              f"{row['standing'][-1]:+8.1f}")
    print(f"\n{'site':8s} mean |bias| kept / all / wheel / gate>={threshold:g} / floor / noise [%]   "
          "RMSE all / kept [cm]   mean signed bias kept / from standing pairs [%]")
    for site, row in per_site.items():
        print(f"{site:8s} {np.mean(np.abs(row['sal'])):6.2f} {np.mean(np.abs(row['all'])):6.2f} "
              f"{np.mean(np.abs(row['wheel'])):6.2f} {np.nanmean(np.abs(row['thr'])):6.2f} "
              f"{np.nanmean(np.abs(row['floor'])):6.2f} {np.nanmean(row['noise']):6.2f}        "
              f"{100 * np.sqrt(np.mean(row['se'])):6.2f} "
              f"{100 * np.sqrt(np.mean(row['se_sal'])):6.2f}   {np.mean(row['sal']):+6.2f} "
              f"{np.mean(row['standing']):+6.2f}")
    print(f"\n{'site':8s} along-track roughness of kept windows, median standing / moving (noise alone "
          f"{NOISE_ROUGHNESS:.2f}); moving ones at least 0.9 x that: most of their energy once the mean trace is "
          "removed is noise [%]")
    for site in SITES:
        mine = [q for q in split if q.site == site]
        standing = np.concatenate([q.rough[q.kept & q.standing] for q in mine])
        moving = np.concatenate([q.rough[q.kept & ~q.standing] for q in mine])
        print(f"{site:8s} {np.median(standing):6.2f} {np.median(moving):6.2f} "
              f"{100 * np.mean(moving >= 0.9 * NOISE_ROUGHNESS):6.1f}")
    print(f"\n{'site':8s} slope of the estimate on the truth over the moving pairs (above {MOVING_M * 100:g} cm; "
          "1: reads the speed, 0: reads its prior): all / kept by the gate / not kept / top quartile of reflector SNR")
    for site in SITES:
        mine = [q for q in split if q.site == site]
        moving = [q.ok & (q.true > MOVING_M) for q in mine]
        true, kept, snr = (_pooled([getattr(q, k) for q in mine], moving) for k in ("true", "kept", "snr"))
        est = _pooled([est_by_seq[q.name] for q in mine], moving)
        top = snr >= np.nanquantile(snr, 0.75) if np.isfinite(snr).any() else np.zeros_like(kept)
        cells = [np.polyfit(true[x], est[x], 1)[0] if x.sum() > 2 else float("nan")
                 for x in (np.ones_like(kept), kept, ~kept, top)]
        print(f"{site:8s} " + " ".join(f"{c:6.2f}" for c in cells))


def _pooled(per_seq: list[np.ndarray], masks: list[np.ndarray]) -> np.ndarray:
    """The masked values of several sequences, one after the other."""
    return np.concatenate([x[m] for x, m in zip(per_seq, masks, strict=True)])


def compare(split: list[TestSequence], models: dict[str, dict[str, np.ndarray]]) -> None:
    """Several models side by side: mean |bias| on kept pairs per site, as estimated and with the standing
    pairs read exactly; how alike their per-sequence biases are (mean pairwise correlation); and the bias
    of their average estimate."""
    def biases(est_by_seq: dict[str, np.ndarray], *, standing_exact: bool = False) -> np.ndarray:
        out = []
        for q in split:
            est = np.where(q.standing, q.true, est_by_seq[q.name]) if standing_exact else est_by_seq[q.name]
            out.append(_bias_pct(est[q.kept], q.true[q.kept]))
        return np.array(out)

    sites = np.array([q.site for q in split])
    ensemble = {q.name: np.mean([m[q.name] for m in models.values()], axis=0) for q in split}
    rows = {name: (biases(est), biases(est, standing_exact=True))
            for name, est in {**models, "ensemble mean": ensemble}.items()}
    wheel = np.array([_bias_pct(q.wheel[q.kept], q.true[q.kept]) for q in split])
    rows["wheel encoder"] = (wheel, wheel)
    print(f"\n{'model':24s} " + " ".join(f"{s:>8s}" for s in SITES) + " | the same, standing pairs read exactly"
          "   mean |bias| on kept pairs [%]")
    for name, (b, b_exact) in rows.items():
        print(f"{name[-24:]:24s} " + " ".join(f"{np.mean(np.abs(b[sites == s])):8.2f}" for s in SITES) + " | "
              + " ".join(f"{np.mean(np.abs(b_exact[sites == s])):8.2f}" for s in SITES))
    per_model = np.array([rows[n][0] for n in models])
    corr = np.corrcoef(per_model)[np.triu_indices(len(models), 1)]
    print(f"mean pairwise correlation of the {len(split)} per-sequence biases between the {len(models)} models: "
          f"{np.mean(corr):.2f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python analyses/odom_bias.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--weights", type=Path, nargs="+", default=[None], metavar="FILE",
                   help="GPR-OdomNet weights (default: the shipped ones); several are also compared")
    p.add_argument("--data-dir", type=Path, default=Path("data/benchmark"),
                   help="benchmark sequences, generated there when missing (default data/benchmark)")
    p.add_argument("--train-extra", type=int, default=None, metavar="N",
                   help="train first, with N extra sequences per site (0: the benchmark's training split alone)")
    p.add_argument("--extra-dir", type=Path, default=Path("data/extra"), help="where the extra sequences go")
    p.add_argument("--recipe", choices=("current", "shipped"), default="current", help="training recipe")
    p.add_argument("--threshold", type=float, default=0.5, help="a stricter gate threshold to compare (default 0.5)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE", help="TrainConfig overrides")
    p.add_argument("--model-set", nargs="*", default=[], metavar="FIELD=VALUE", help="ModelConfig overrides")
    p.add_argument("--time-budget", type=float, default=330.0, help="training wall-time budget [s]")
    p.add_argument("--out", type=Path, default=Path("/tmp/odom_bias_study.pt"), help="weights to write")
    args = p.parse_args(argv)
    weights = [train_with_extra(args)] if args.train_extra is not None else args.weights
    split = load_test_split(args.data_dir, args.threshold)
    models = {}
    for w in weights:
        print(f"\n== {w or 'shipped GPR-OdomNet'}")
        models[str(w or "shipped")] = estimates(w, split)
        evaluate(split, models[str(w or "shipped")], args.threshold)
    if len(models) > 1:
        compare(split, models)
    return 0


if __name__ == "__main__":
    sys.exit(main())
