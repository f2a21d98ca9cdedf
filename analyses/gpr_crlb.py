"""Analysis: how well could any reader of the radar traces measure the cart's speed? (Cramer-Rao bound)

Run (from the repository root): ``python analyses/gpr_crlb.py [--window 64]``

For every test sequence of the benchmark it simulates the sequence again (deterministic per seed),
renders the noise-free reflector echoes (points, pipes, rebar; not the planar interfaces, which look
the same at every speed) of consecutive disjoint windows of ``--window`` traces, and computes the
Fisher information those carry about a
speed scale ``e``: the window's trace positions stretched by ``1 + e`` about its centre trace, as a
faster cart would have laid them. Nuisance parameters: an along-track shift of the window and an
amplitude scale. The noise is the site's white noise (``SiteModel.noise_counts``, raw counts). Then
``sigma_e = sqrt((F^-1)_ee)`` bounds the relative speed error of any unbiased reader of that window.

The bound is optimistic: the reader is told the subsurface (where every reflector lies) and only the
speed is unknown. A real reader must find the reflectors too, and preprocessing only loses
information. So the figures are a floor: if the floor were above the wheel encoder's bias, GPR
odometry could not beat the encoder on this generator (issue #6); where it is far below, the data
allow it and the estimator is what falls short.

Per sequence: the median and 90th percentile of ``sigma_e`` over moving windows; the share of
windows an ideal gate keeps (``sigma_e`` below 5 %); and the expected |scale bias| of an efficient
reader over those, ``sqrt(2 / pi) * sqrt(sum (sigma_e d)^2) / sum d`` (windows independent, d the
distance each covers), with and without the wave-speed floor (the reader converts with the site's
mean wave speed; the local one varies along the track: ``sum d v_mean / v_local / sum d - 1``).
Beside it the wheel encoder's scale bias on the same sequence (its total over the total station's).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

SITES = ("gates_g", "nsh_b", "nsh_h")
SIGMA_KEEP = 0.05
"""An ideal gate keeps the windows whose bound is below this relative speed error."""
STRETCH = 0.01
SHIFT_M = 0.005
MOVING_M = 0.05
"""Windows covering less than this are standing (no speed to read)."""


def window_bounds(sim, window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001 - Simulation
    """Per disjoint moving window of a simulated sequence: the bound sigma_e (N,), the distance it covers
    d (N,) [m] and its mean v_mean / v_local (N,)."""
    from gpr_sim.radar import T_TX_NS, TracePath, reflection_traces

    truth, model = sim.truth, sim.subsurface.model
    xy = truth.trace_p_world_m[:, :2]
    v_local = truth.trace_wave_speed_mpns
    q = truth.quat_xyzw
    yaw = np.interp(truth.trace_t_ns, truth.t_ns, np.unwrap(2.0 * np.arctan2(q[:, 2], q[:, 3])))

    sig, dist, ratio = [], [], []
    for c0 in range(0, xy.shape[0] - window + 1, window):
        sl = slice(c0, c0 + window)
        p = xy[sl]
        d = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        if d < MOVING_M:
            continue
        centre = p[window // 2]
        along = (p[-1] - p[0]) / max(float(np.linalg.norm(p[-1] - p[0])), 1e-9)

        def echoes(stretch: float, shift_m: float, sl: slice = sl, p: np.ndarray = p,
                   centre: np.ndarray = centre, along: np.ndarray = along) -> np.ndarray:
            moved = centre + (1.0 + stretch) * (p - centre) + shift_m * along
            path = TracePath(moved, yaw[sl], v_local[sl], np.full(window, T_TX_NS))
            return reflection_traces(path, sim.subsurface)[0].ravel()

        jac = np.stack([
            (echoes(STRETCH, 0.0) - echoes(-STRETCH, 0.0)) / (2 * STRETCH),
            (echoes(0.0, SHIFT_M) - echoes(0.0, -SHIFT_M)) / (2 * SHIFT_M),
            echoes(0.0, 0.0),
        ], axis=1) / model.noise_counts
        try:
            s = float(np.sqrt(np.linalg.inv(jac.T @ jac)[0, 0]))
        except np.linalg.LinAlgError:
            s = np.inf
        sig.append(s if np.isfinite(s) else np.inf)
        dist.append(d)
        ratio.append(float(np.mean(model.wave_speed_mpns / v_local[sl])))
    return np.array(sig), np.array(dist), np.array(ratio)


def wheel_bias_pct(sequence) -> float:  # noqa: ANN001 - bag_convert.tables.CmuGprSequence
    """The wheel encoder's scale bias [%] over a sequence: its travelled distance over the total station's."""
    from gpr_training.odom.config import LabelConfig
    from gpr_training.odom.dataset import label_intervals

    t = sequence.gpr.t_ns[::8]
    lab = label_intervals(sequence, t[:-1], t[1:], LabelConfig())
    ok = lab.valid & np.isfinite(lab.dist_m)
    return 100.0 * (np.abs(lab.wheel_m[ok]).sum() / np.abs(lab.dist_m[ok]).sum() - 1.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--window", type=int, default=64, help="traces per window (W); default 64")
    args = parser.parse_args(argv)

    from gpr_sim.benchmark import load_benchmark
    from gpr_sim.sequence import simulate

    print(f"{'sequence':12s} {'windows':>7s} {'median':>7s} {'p90':>7s} {'kept':>5s} "
          f"{'E|bias| kept':>12s} {'+ wave speed':>12s} {'wheel':>6s}   [sigma_e and biases in %]")
    per_site: dict[str, list[tuple[float, float, float]]] = {s: [] for s in SITES}
    for entry in load_benchmark().select(split="test"):
        sim = simulate(entry.config())
        sig, d, ratio = window_bounds(sim, args.window)
        keep = sig < SIGMA_KEEP
        e_bias = np.sqrt(2 / np.pi) * np.sqrt(np.sum((sig[keep] * d[keep]) ** 2)) / d[keep].sum()
        floor = np.sum(d[keep] * ratio[keep]) / d[keep].sum() - 1.0
        total = np.sqrt(e_bias**2 + floor**2)
        wheel = wheel_bias_pct(sim.sequence)
        per_site[entry.site].append((100 * e_bias, 100 * total, abs(wheel)))
        finite = sig[np.isfinite(sig)]
        print(f"{entry.site + '_' + str(entry.seed):12s} {sig.size:7d} {100 * np.median(sig):7.2f} "
              f"{100 * np.percentile(finite, 90):7.2f} {100 * keep.mean():4.0f}% {100 * e_bias:12.2f} "
              f"{100 * total:12.2f} {wheel:+6.2f}", flush=True)
    print(f"\n{'site':8s} mean over sequences: E|bias| of an efficient reader on kept windows / with the wave-speed "
          "floor / wheel encoder's |bias| [%]")
    for site, rows in per_site.items():
        a = np.array(rows)
        print(f"{site:8s} {a[:, 0].mean():6.2f} {a[:, 1].mean():6.2f} {a[:, 2].mean():6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
