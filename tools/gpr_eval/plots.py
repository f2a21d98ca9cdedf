"""Figures of an evaluation (matplotlib, Agg): trajectories, ATE over time, B-scan pairs and gates.

Per sequence: ``trajectory_<name>.png`` (each mode's final trajectory, SE(3)-aligned, on the
total-station track), ``ate_<name>.png`` (position error over time per mode, with the gate
decisions along the track below) and ``pairs_<name>.png`` (salient and feature-sparse B-scan
pairs with their scores). For the whole run: ``weighted_ate.png`` (Table II as bars).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gpr_eval.config import MODES  # noqa: E402

COLORS = {"imu_we": "tab:orange", "continuous": "tab:blue", "intermittent": "tab:green"}
LABELS = {"imu_we": "IMU + wheel encoder", "continuous": "continuous fusion (every pair)",
          "intermittent": "intermittent fusion (gated pairs)"}


def _save(fig, path: Path) -> Path:  # noqa: ANN001 - a matplotlib Figure
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_trajectories(result, out_dir: Path) -> Path:  # noqa: ANN001 - gpr_eval.pipeline.SequenceResult
    """Ground truth and every mode's final trajectory (aligned to it) seen from above."""
    fig, ax = plt.subplots(figsize=(7.5, 6.0), layout="constrained")
    ax.plot(result.gt_p_m[:, 0], result.gt_p_m[:, 1], ".", color="black", ms=2, label="total station")
    for mode in MODES:
        if mode not in result.modes:
            continue
        m = result.modes[mode]
        p = m.ate.align(m.run.final.p_odom_m)
        ax.plot(p[:, 0], p[:, 1], "-", color=COLORS[mode], lw=1.2,
                label=f"{LABELS[mode]}: ATE {m.ate.ate_m:.3f} m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (total-station frame)")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{result.name}\n{result.site}, {result.length_m:.0f} m, {result.duration_s:.0f} s", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, Path(out_dir) / f"trajectory_{result.name}.png")


def plot_ate_over_time(result, out_dir: Path, *, gate_variant: str = "hvs") -> Path:  # noqa: ANN001
    """Position error after alignment over time, per mode (final solid, published dashed)."""
    fig, (ax, strip) = plt.subplots(2, 1, figsize=(9.0, 5.0), sharex=True, layout="constrained",
                                    gridspec_kw={"height_ratios": [5, 1]})
    t0 = int(result.gt_t_ns[0]) if result.gt_t_ns.size else 0
    for mode in MODES:
        if mode not in result.modes:
            continue
        m = result.modes[mode]
        ax.plot((m.ate.t_ns - t0) * 1e-9, m.ate.error_m, "-", color=COLORS[mode], lw=1.0,
                label=f"{LABELS[mode]} (ATE {m.ate.ate_m:.3f} m)")
        ax.plot((m.ate_causal.t_ns - t0) * 1e-9, m.ate_causal.error_m, "--", color=COLORS[mode], lw=0.6,
                alpha=0.7)
    ax.set_ylabel("position error [m]")
    ax.set_title(f"{result.name}: error after SE(3) alignment (solid: final, dashed: as published)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    pairs = result.pairs
    if gate_variant in pairs.salient and len(pairs):
        mid = (pairs.t_prev_ns + (pairs.t_curr_ns - pairs.t_prev_ns) // 2 - t0) * 1e-9
        keep = pairs.salient[gate_variant]
        strip.vlines(mid[keep], 0.5, 1.0, color="tab:green", lw=0.8)
        strip.vlines(mid[~keep], 0.0, 0.5, color="tab:red", lw=0.8)
        strip.set_yticks([0.25, 0.75], ["sparse", "salient"], fontsize=8)
    else:
        strip.set_yticks([])
    strip.set_ylim(0, 1)
    strip.set_xlabel("time since the first total-station fix [s]")
    return _save(fig, Path(out_dir) / f"ate_{result.name}.png")


def choose_pairs(salient: np.ndarray, n: int) -> np.ndarray:
    """Indices of up to ``n`` pairs, half salient and half not, spread evenly along the track."""
    out = []
    for want, group in ((n - n // 2, np.flatnonzero(salient)), (n // 2, np.flatnonzero(~salient))):
        if group.size:
            pick = np.unique(np.linspace(0, group.size - 1, min(want, group.size)).round().astype(int))
            out.append(group[pick])
    return np.sort(np.concatenate(out)) if out else np.zeros(0, int)


def plot_gate_pairs(result, bscan: Sequence, out_dir: Path, *, gate_variant: str = "hvs",  # noqa: ANN001
                    n: int = 8) -> Path | None:
    """B-scan pairs (prev | curr) with the gate's score and decision and the odometry error."""
    pairs = result.pairs
    if gate_variant not in pairs.salient or not len(pairs):
        return None
    idx = choose_pairs(pairs.salient[gate_variant], n)
    cols = 4
    rows = int(np.ceil(idx.size / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), layout="constrained", squeeze=False)
    err = np.abs(pairs.signed_m - pairs.true_m) * 100.0
    for ax in axes.ravel():
        ax.axis("off")
    for ax, i in zip(axes.ravel(), idx.tolist(), strict=False):
        p = bscan[i]
        img = np.concatenate([p.prev, np.full((p.prev.shape[0], 2), np.nan), p.curr], axis=1)
        lim = float(np.nanpercentile(np.abs(img), 99)) or 1.0
        ax.imshow(img, aspect="auto", cmap="gray", vmin=-lim, vmax=lim)
        ok = bool(pairs.salient[gate_variant][i])
        e = f"{err[i]:.1f} cm" if np.isfinite(err[i]) else "n/a"
        ax.set_title(f"pair {int(pairs.pair_index[i])}: {'salient' if ok else 'sparse'} "
                     f"{pairs.scores[gate_variant][i]:.3f}\n|odometry error| {e}", fontsize=8,
                     color="tab:green" if ok else "tab:red")
        ax.axis("on")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(f"{result.name}: {gate_variant.upper()} gate (threshold "
                 f"{result.thresholds.get(gate_variant, float('nan')):.3f}); prev | curr window", fontsize=10)
    return _save(fig, Path(out_dir) / f"pairs_{result.name}.png")


def plot_weighted_ate(weighted: Mapping[str, Mapping[str, float | None]], out_dir: Path) -> Path:
    """Table II as grouped bars: Weighted-ATE per site (and overall) and mode."""
    groups = list(weighted)
    fig, ax = plt.subplots(figsize=(7.5, 4.0), layout="constrained")
    width = 0.8 / len(MODES)
    for j, mode in enumerate(MODES):
        vals = [weighted[g].get(mode) for g in groups]
        y = [np.nan if v is None else v for v in vals]
        ax.bar(np.arange(len(groups)) + (j - 1) * width, y, width, color=COLORS[mode], label=LABELS[mode])
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set_ylabel("Weighted-ATE [m]")
    ax.set_title("Weighted-ATE per site and mode (paper eq. 7)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, Path(out_dir) / "weighted_ate.png")


def plot_reading(results: Sequence, out_dir: Path, *, gate_variant: str = "hvs") -> list[Path]:  # noqa: ANN001
    """Per site, |estimate| against |truth| of every labelled pair for each reader that ran (GPR-OdomNet,
    its paper architecture, the model-based reader, the wheel encoder), salient pairs in colour:
    ``reading_<site>.png``."""
    out: list[Path] = []
    for site in dict.fromkeys(r.site for r in results):
        pairs = [r.pairs for r in results if r.site == site]
        cat = np.concatenate
        true = np.abs(cat([p.true_m for p in pairs]))
        valid = cat([p.valid for p in pairs]).astype(bool)
        sal = cat([p.salient.get(gate_variant, np.zeros(len(p), bool)) for p in pairs]).astype(bool)
        readers = {"GPR-OdomNet": np.abs(cat([p.signed_m for p in pairs])),
                   "GPR-OdomNet (paper architecture)": np.abs(cat([p.reader_signed_m("odomnet_paper") for p in pairs])),
                   "model-based reader": np.abs(cat([p.reader_signed_m("model_based") for p in pairs])),
                   "wheel encoder": np.abs(cat([p.wheel_m for p in pairs]))}
        readers = {k: v for k, v in readers.items() if np.isfinite(v[valid]).any()}
        fig, axes = plt.subplots(1, len(readers), figsize=(4.0 * len(readers), 4.0), layout="constrained",
                                 squeeze=False)
        top = float(np.nanmax(true[valid])) * 1.15 if valid.any() else 1.0
        for ax, (name, est) in zip(axes[0], readers.items(), strict=True):
            ax.plot([0, top], [0, top], color="k", lw=0.8)
            ax.scatter(true[valid & ~sal], est[valid & ~sal], s=3, color="0.6", label="not salient")
            ax.scatter(true[valid & sal], est[valid & sal], s=3, color="tab:blue",
                       label=f"{gate_variant.upper()} salient")
            ax.set(xlim=(0, top), ylim=(0, top), xlabel="true distance per pair [m]", title=name)
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel("estimate [m]")
        axes[0][0].legend(fontsize=8, markerscale=3)
        fig.suptitle(f"{site}: does the odometry read the speed?", fontsize=10)
        out.append(_save(fig, Path(out_dir) / f"reading_{site}.png"))
    return out


def plot_sweep(sweep: Sequence[Mapping], out_dir: Path) -> Path:
    """The wheel sweep: overall Weighted-ATE of each mode (and the exact-GPR ceiling) against the wheel's error."""
    fig, ax = plt.subplots(figsize=(7.5, 4.0), layout="constrained")
    x = np.arange(len(sweep))
    for mode in ("imu_we", "continuous", "intermittent", "oracle_gpr"):
        y = [row["weighted_ate_m"]["overall"].get(mode) for row in sweep]
        ax.plot(x, [np.nan if v is None else v for v in y], "o-" if mode != "oracle_gpr" else "s--",
                color=COLORS.get(mode, "0.4"), label=LABELS.get(mode, "exact GPR distances (ceiling)"))
    ax.set_xticks(x, [f"{100 * r['radius_error']:.1f} %\n{r['slips_per_min']:g}/min" for r in sweep])
    ax.set_xlabel("wheel radius error / slip episodes per minute")
    ax.set_ylabel("Weighted-ATE overall [m]")
    ax.set_title("When GPR pays off: the modes as the wheel gets worse", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, Path(out_dir) / "sweep_wheel.png")
