"""Analysis: what GPR quality the fusion graph needs to cut the wheel encoder's drift.

Run: ``python analyses/gpr_oracle.py [--split val] [--biases 0 0.01 0.03 0.05] [--noises 0 0.05 0.1]
[--graph old:wheel_scale_state=false --graph new:wheel_scale_state=true] [--out /tmp/oracle.json]``
(from the repository root; the benchmark's test split, or ``--split``, generated into ``--data-dir``
when missing).

Every sequence is prepared once (preprocessing and both networks; cached in ``--cache``).
Then, per graph variant (``NAME:field=value,...`` over `FusionConfig`), it runs IMU+WE once and
continuous fusion with every oracle (``EvalConfig.gpr_source: oracle``: each pair's total-station
label times ``1 + bias`` plus white noise of std ``noise``, reported with that variance, or with
``--oracle-variance calibrated`` with its bias in the variance too: `gpr_eval.pairs.oracle_pairs`), plus
continuous and intermittent fusion with the network's distances and with the best reader of a pair's
(``EvalConfig.gpr_source: ideal``, `gpr_eval.ideal`: each pair's block's mean speed where its echoes are
over the noise, reported with its own mean squared error: what any pair reader could gain, ``--no-ideal``
skips it). Three reference rows bound the
wheel's share of the drift: IMU+WE with the wheel's (hidden, synthetic) radius error removed, with its
readings during the slip episodes dropped (what a slip detector that knew every slip would leave), and
with the wheel reading the true forward speed. ``--gyro-noise-scale F`` runs every row with the gyro's white noise
times F (from the truth; `_quieter_gyro`): how much of what is left is the heading the gyro gives.
Prints Weighted-ATE per site and overall, the published (fixed-lag) trajectory's overall and on how many sequences
the final one is above it, and writes every number to ``--out``.
One fusion run per sequence at a time: ~3 s each on this machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pickle
import sys
import time
from pathlib import Path

SITES = ("gates_g", "nsh_b", "nsh_h")


def _parse_graph(text: str) -> tuple[str, dict[str, object]]:
    name, _, rest = text.partition(":")
    fields: dict[str, object] = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        fields[key] = json.loads(value) if value not in ("true", "false") else value == "true"
    return name, fields


def _split_folders(data_dir: Path, split: str) -> list[Path]:
    from gpr_sim.benchmark import ensure_folders, load_benchmark

    return ensure_folders(load_benchmark().select(split=split), data_dir, say=lambda line: print(line, file=sys.stderr))


def _prepared(folders: list[Path], cache: Path) -> list:
    from gpr_eval.config import EvalConfig
    from gpr_eval.pipeline import PipelineConfig, prepare_sequence

    config = PipelineConfig(eval=EvalConfig(model_based_reader=False))  # its rows are not used here
    names = [f.name for f in folders]
    if cache.is_file():
        with cache.open("rb") as fh:
            stored = pickle.load(fh)  # noqa: S301 - our own cache file
        if [p.name for p in stored] == names:
            return stored
    out = []
    for f in folders:
        print(f"preparing {f.name}", file=sys.stderr)
        out.append(dataclasses.replace(prepare_sequence(f, config), bscan=[]))
    with cache.open("wb") as fh:
        pickle.dump(out, fh)
    return out


#: The reference rows' wheels (`_wheel_corrected`), each with its row key.
WHEEL_REFERENCES = {"scale": "wheel_scale_fixed", "slips": "wheel_slips_dropped", "exact": "wheel_exact"}


def _wheel_corrected(prepared, how: str) -> object:  # noqa: ANN001 - gpr_eval.pipeline.PreparedSequence
    """The sequence with the wheel corrected from the synthetic truth: ``scale``, its radius error removed (reading =
    rolled / (1 + e)); ``slips``, its readings during a slip episode dropped (what a detector that knew every slip
    would leave), the radius error kept; ``exact``, reading the true forward body speed (no scale error, slip or
    quantization)."""
    import numpy as np

    from gpr_sim.truth import load_truth

    truth = load_truth(prepared.folder)
    s = prepared.streams
    if how == "slips":
        t = s.wheel_t_ns
        slipping = np.zeros(t.size, dtype=bool)
        for start_ns, end_ns in np.asarray(truth.wheel_slip_spans_ns, dtype=np.int64).reshape(-1, 2):
            slipping |= (t >= start_ns) & (t <= end_ns)
        keep = ~slipping
        return dataclasses.replace(prepared, streams=dataclasses.replace(
            s, wheel_t_ns=t[keep], wheel_v_mps=s.wheel_v_mps[keep], wheel_var_m2ps2=s.wheel_var_m2ps2[keep]))
    # the exact wheel is the evaluation's own perfect wheel (`imu_we_exact_wheel`)
    v = prepared.exact_wheel_v_mps if how == "exact" else s.wheel_v_mps * (1.0 + float(truth.wheel_scale_error))
    return dataclasses.replace(prepared, streams=dataclasses.replace(s, wheel_v_mps=v))


def _quieter_gyro(prepared, scale: float) -> object:  # noqa: ANN001 - gpr_eval.pipeline.PreparedSequence
    """The sequence with its gyro's white noise times ``scale``, from the synthetic truth: each sample is the true
    rate plus the true bias plus ``scale`` times what the recorded sample has beyond those two. The bias and its
    drift, and every other stream, stay as recorded."""
    import numpy as np

    from gpr_sim.truth import load_truth

    truth = load_truth(prepared.folder)
    s = prepared.streams
    clean = np.stack([np.interp(s.imu_t_ns, truth.t_ns, truth.omega_body_radps[:, j] + truth.gyro_bias_radps[:, j])
                      for j in range(3)], axis=1)
    gyro = clean + scale * (s.gyro_radps - clean)
    return dataclasses.replace(prepared, streams=dataclasses.replace(s, gyro_radps=gyro))


def _reference_config(base, how: str):  # noqa: ANN001, ANN202 - PipelineConfig
    """The graph a reference row runs: ``base``, except that the exact wheel is taken as read, as the evaluation's
    ceiling takes it (`PipelineConfig.fusion_for`)."""
    return base if how != "exact" else dataclasses.replace(base, fusion=base.fusion_for("imu_we_exact_wheel"))


def _weighted(ates: list[tuple[str, float, float]]) -> dict[str, float]:
    from gpr_eval.ate import weighted_ate

    out = {}
    for group in (*SITES, "overall"):
        sel = [(a, w) for site, a, w in ates if group in ("overall", site)]
        if sel:
            out[group] = round(float(weighted_ate([a for a, _ in sel], [w for _, w in sel])), 4)
    return out


def _ideal_reading(prepared: list) -> dict[str, float]:
    """What the best reader of a pair reads: the share of the pairs, its RMSE on them [cm] (the median over the
    sequences of what each reports), and its mean |per-sequence scale bias| [%] against the labels."""
    import numpy as np

    from gpr_eval.config import EvalConfig
    from gpr_eval.pipeline import PipelineConfig, fused_pairs

    config = PipelineConfig(eval=EvalConfig(gpr_source="ideal"))
    read, sigma, bias = [], [], []
    for p in prepared:
        table = fused_pairs(p, config)
        ok = np.isfinite(table.dist_m)
        read.append(ok)
        sigma.append(float(np.sqrt(table.variance_m2[0])))
        bias.append(float(np.sum(table.dist_m[ok]) / np.sum(np.abs(table.true_m[ok])) - 1.0))
    return {"read_share": float(np.mean(np.concatenate(read))), "rmse_cm_median": 100 * float(np.median(sigma)),
            "abs_scale_bias_pct_mean": 100 * float(np.mean(np.abs(bias)))}


def _run(prepared: list, config, mode: str) -> dict:  # noqa: ANN001 - PipelineConfig
    from gpr_eval.pipeline import evaluate_prepared

    ates, published, per_seq, resets = [], [], {}, 0
    for p in prepared:
        r = evaluate_prepared(p, config, modes=(mode,))
        m = r.modes[mode]
        ates.append((p.site, m.ate.ate_m, p.length_m))
        published.append((p.site, m.ate_causal.ate_m, p.length_m))
        per_seq[p.name] = {"final": round(float(m.ate.ate_m), 4), "published": round(float(m.ate_causal.ate_m), 4)}
        resets += m.run.counters["resets"]
    above = sum(final[1] > pub[1] for final, pub in zip(ates, published, strict=True))
    return {"weighted_ate_m": _weighted(ates), "published_weighted_ate_m": _weighted(published),
            "final_above_published": above, "sequences": per_seq, "resets": resets}


def main(argv: list[str] | None = None) -> None:
    from gpr_eval.config import ORACLE_VARIANCES

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--biases", nargs="+", type=float, default=[0.0, 0.01, 0.03, 0.05])
    parser.add_argument("--noises", nargs="+", type=float, default=[0.0, 0.05, 0.1], metavar="M")
    parser.add_argument("--graph", action="append", default=None, metavar="NAME:FIELD=VALUE,...",
                        help="a fusion graph variant (repeatable; default: the current defaults, 'default:')")
    parser.add_argument("--oracle-variance", nargs="+", choices=ORACLE_VARIANCES, default=["claimed"],
                        help="what variance the oracles report (EvalConfig.oracle_variance); each one is a grid "
                        "(default claimed)")
    parser.add_argument("--no-network", action="store_true", help="skip the network rows")
    parser.add_argument("--no-reference", action="store_true", help="skip the wheel-corrected reference rows")
    parser.add_argument("--no-ideal", action="store_true", help="skip the rows of the best reader of a pair")
    parser.add_argument("--gyro-noise-scale", type=float, default=1.0, metavar="F",
                        help="every row with the gyro's white noise times F, and the graph told so (its "
                        "imu_gyro_noise_density times F): the share of the error that is the gyro's heading (default "
                        "1, the gyro as recorded)")
    parser.add_argument("--split", choices=("val", "test"), default="test", help="benchmark split (default test)")
    parser.add_argument("--data-dir", type=Path, default=Path("data/benchmark"))
    parser.add_argument("--cache", type=Path, default=Path("/tmp/gpr_oracle_prepared.pkl"))
    parser.add_argument("--out", type=Path, default=Path("/tmp/gpr_oracle.json"))
    args = parser.parse_args(argv)

    from gpr_eval.config import EvalConfig
    from gpr_eval.pipeline import PipelineConfig
    from gpr_fusion import FusionConfig

    prepared = _prepared(_split_folders(args.data_dir, args.split), args.cache)
    if args.gyro_noise_scale != 1.0:
        prepared = [_quieter_gyro(p, args.gyro_noise_scale) for p in prepared]
    rows: list[dict] = []

    def row(graph: str, source: str, mode: str, result: dict, **extra: float) -> None:
        rows.append({"graph": graph, "source": source, "mode": mode, **extra, **result})
        w = result["weighted_ate_m"]
        label = " ".join(f"{k}={v:g}" for k, v in extra.items())
        print(f"{graph:<10} {source:<8} {mode:<13} {label:<22} overall {w['overall']:.3f}  "
              + "  ".join(f"{s} {w[s]:.3f}" for s in SITES if s in w) + f"  resets {result['resets']}"
              + f"  published {result['published_weighted_ate_m']['overall']:.3f}, final above it "
              f"{result['final_above_published']} of {len(result['sequences'])}", flush=True)

    for text in args.graph or ["default:"]:
        graph, fields = _parse_graph(text)
        fusion = FusionConfig().replace(**fields)
        fusion = fusion.replace(imu_gyro_noise_density=fusion.imu_gyro_noise_density * args.gyro_noise_scale)
        t0 = time.perf_counter()
        base = PipelineConfig(fusion=fusion)
        row(graph, "-", "imu_we", _run(prepared, base, "imu_we"))
        if not args.no_reference:
            for how, key in WHEEL_REFERENCES.items():
                fixed = [_wheel_corrected(p, how) for p in prepared]
                row(graph, "-", "imu_we", _run(fixed, _reference_config(base, how), "imu_we"), **{key: 1})
        if not args.no_network:
            for mode in ("continuous", "intermittent"):
                row(graph, "network", mode, _run(prepared, base, mode))
        if not args.no_ideal:
            reading = _ideal_reading(prepared)
            print(f"the best reader of a pair reads {100 * reading['read_share']:.1f} % of the pairs, "
                  f"{reading['rmse_cm_median']:.2f} cm per pair (median over the sequences), mean |scale bias| "
                  f"{reading['abs_scale_bias_pct_mean']:.2f} %", flush=True)
            ideal = PipelineConfig(eval=EvalConfig(gpr_source="ideal"), fusion=fusion)
            for mode in ("continuous", "intermittent"):
                row(graph, "ideal", mode, _run(prepared, ideal, mode))
        for variance in args.oracle_variance:
            for bias in args.biases:
                for noise in args.noises:
                    ev = EvalConfig(gpr_source="oracle", oracle_bias=bias, oracle_noise_m=noise,
                                    oracle_variance=variance)
                    source = "oracle" if variance == "claimed" else "oracle_c"
                    row(graph, source, "continuous", _run(prepared, PipelineConfig(eval=ev, fusion=fusion),
                                                           "continuous"), bias=bias, noise_m=noise)
        print(f"({graph}: {time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    args.out.write_text(json.dumps({"gyro_noise_scale": args.gyro_noise_scale, "rows": rows}, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
