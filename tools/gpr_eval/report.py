"""results.json (every number of an evaluation) and its markdown report (the paper's Tables I, II).

`build_results` turns the per-sequence results into one JSON document:

- ``sequences``: per sequence ``name``, ``site``, ``length_m``, ``duration_s``, ``ate_m`` (the
  final trajectory: the batch solve of the run's factors) and ``ate_causal_m`` (as published at
  each update), each mode -> m; ``lateral_steps``: mode -> final / published ->
  ``max_lateral_step_m`` and ``steps_over_10cm`` (`gpr_eval.trajectories`); ``batch``: mode ->
  the batch solve's iterations, error at the online estimate and at the solution, failure;
- ``weighted_ate_m`` / ``weighted_ate_causal_m``: per site and ``overall``, mode -> m (eq. 7), the
  reference modes (``reference_modes``: ``oracle_gpr``, ``imu_we_exact_wheel``) beside the three;
- ``weighted_ate_interval_m``: per site and ``overall``, mode -> [low, high], a 90 % bootstrap interval over
  the sequences (drawn within each site); ``weighted_ate_difference_interval_m``: the same for the differences
  ``continuous-imu_we``, ``intermittent-imu_we``, ``intermittent-continuous``;
- ``gain_captured``: per site and ``overall``, per GPR mode (and ``oracle_gpr``, 1 by construction),
  (IMU+WE - mode) / (IMU+WE - oracle_gpr): the share of what exact GPR distances would gain;
- ``displacement_rmse_cm``: per site and ``overall``, for ``odomnet`` (all pairs), the gates
  ``hvs`` ``hv`` ``hs`` ``vs`` (the pairs each keeps) and ``wheel_encoder`` (the encoder over
  the same pair intervals), ``model_based`` (the model-based reader over every pair, 0 where it
  reads nothing) and ``model_based_read`` (over the pairs it reads): ``rmse_cm``, ``kept_fraction``,
  ``n_pairs``;
- ``odometry_reading``: per site and ``overall``, per reader (``odomnet``, ``model_based``,
  ``wheel_encoder``): ``slope_all`` / ``slope_salient`` (least-squares slope of |estimate| on |truth|
  over the moving pairs, truth >= 5 cm, all / kept by the gate) and ``standstill_mean_cm`` (mean
  |estimate| over the pairs whose truth is below 1 cm);
- ``gpr_nees``: per site and ``overall``, per GPR mode, ``mean`` / ``median`` / ``n`` of the fused
  GPR speeds' normalised squared error against the final trajectory (`gpr_eval.consistency`);
- ``wheel_scale_error_pct``: per site and ``overall`` (generated sequences only), mean |error| in % of the
  wheel's scale at the end of each run against the truth, ``as_read`` (no calibration) and per mode; each
  sequence's ``wheel_scale`` (mode -> the estimator's last scale) and ``wheel_scale_true``;
- ``odometry_bias_pct``: per site and ``overall``, mean |per-sequence scale bias| in % of
  ``gpr`` on the salient pairs, ``wheel_encoder_salient_pairs`` (the encoder over the same
  intervals), ``gpr_all_pairs`` and ``wheel_encoder`` (the encoder over every pair); and, signed,
  ``gpr_signed``, the mean of GPR's per-sequence biases on the salient pairs, with ``gpr_signed_se`` its
  standard error over the sequences (None for one): a site whose scale is off shows here, where the
  mean |bias| mixes it with how much the sequences differ;
- ``ordering``: per site and overall, whether intermittent < continuous < IMU+WE holds (each step by at
  least `ORDER_MARGIN_M`);
- ``sweep`` (with ``gpr-loc evaluate --sweep wheel``): per wheel setting ``radius_error``, ``slips_per_min`` and
  ``weighted_ate_m`` (per site and overall, mode -> m; `gpr_eval.sweep`);
- ``timing`` (wall times, real-time factor: the only part that changes between identical runs)
  and, after an online check, ``online``.

Missing numbers (a mode without weights, an ATE without ground truth) are ``null``.
`render_markdown` lays the tables out as the paper does, ours beside the paper's.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gpr_eval.ate import weighted_ate
from gpr_eval.config import GATE_VARIANTS, MODES, REFERENCE_MODES
from gpr_eval.errors import ResultsError
from gpr_eval.trajectories import step_summary

FORMAT = "gpr_eval.results/1"
SITES = ("gates_g", "nsh_b", "nsh_h")
OVERALL = "overall"

#: The paper's Table I (cm) on the real CMU-GPR data set: model -> site -> RMSE.
PAPER_TABLE_ONE = {
    "odomnet": {"gates_g": 3.894, "nsh_b": 2.136, "nsh_h": 1.982, OVERALL: 2.671},
    "hv": {"gates_g": 3.551, "nsh_b": 2.284, "nsh_h": 1.945, OVERALL: 2.593},
    "hs": {"gates_g": 3.721, "nsh_b": 2.287, "nsh_h": 1.961, OVERALL: 2.656},
    "vs": {"gates_g": 3.774, "nsh_b": 2.322, "nsh_h": 1.951, OVERALL: 2.682},
    "hvs": {"gates_g": 3.504, "nsh_b": 2.048, "nsh_h": 1.834, OVERALL: 2.462},
}
#: The paper's Table II (m): method -> site -> Weighted-ATE; our modes under their keys.
PAPER_TABLE_TWO = {
    "Learned GPR Method [15]": {"gates_g": 1.228, "nsh_b": 0.332, "nsh_h": 0.251, OVERALL: 0.590},
    "SFM [20]": {"gates_g": 0.468, "nsh_b": 0.734, "nsh_h": 0.439, OVERALL: 0.568},
    "DEC [10]": {"gates_g": 0.47, "nsh_b": 0.52, "nsh_h": 0.57, OVERALL: 0.50},
    "imu_we": {"gates_g": 0.588, "nsh_b": 1.074, "nsh_h": 1.015, OVERALL: 0.743},
    "continuous": {"gates_g": 0.353, "nsh_b": 0.751, "nsh_h": 0.380, OVERALL: 0.449},
    "intermittent": {"gates_g": 0.287, "nsh_b": 0.564, "nsh_h": 0.458, OVERALL: 0.368},
}
GPR_MODES = tuple(m for m in MODES if m != "imu_we")
ALL_MODES = MODES + REFERENCE_MODES
EXTRA_READERS = ("odomnet_paper", "model_based")
"""Readers evaluated beside the shipped GPR-OdomNet but not fused (`gpr_eval.pairs.PairTable.readers`)."""
TABLE_ONE_NAMES = {"odomnet": "OdomNet (all pairs)", "odomnet_paper": "OdomNet (paper architecture, all pairs)",
                   "hv": "HV-OdomNet", "hs": "HS-OdomNet",
                   "vs": "VS-OdomNet", "hvs": "HVS-OdomNet",
                   "model_based": "Model-based reader (all pairs; none read = 0)",
                   "model_based_read": "Model-based reader (the pairs it reads)",
                   "wheel_encoder": "Wheel encoder (same pairs)"}
SHORT_MODE_NAMES = {"imu_we": "IMU+WE", "continuous": "continuous", "intermittent": "intermittent"}
"""The modes as sentences name them."""
TABLE_TWO_NAMES = {"imu_we": "IMU & Wheel Encoder", "continuous": "OdomNet (continuous fusion)",
                   "intermittent": "HVS-OdomNet (intermittent fusion)",
                   "oracle_gpr": "Ceiling: continuous fusion of exact GPR distances",
                   "imu_we_exact_wheel": "Ceiling: IMU & a wheel reading the true speed"}


def _num(x: float | None, digits: int = 6) -> float | None:
    """A JSON number (rounded), or None for a missing or non-finite value."""
    if x is None or not math.isfinite(float(x)):
        return None
    return round(float(x), digits)


def _groups(sites: Sequence[str]) -> list[str]:
    present = list(dict.fromkeys(sites))
    return [s for s in SITES if s in present] + sorted(s for s in present if s not in SITES)


def sequence_entry(r) -> dict[str, Any]:  # noqa: ANN001 - gpr_eval.pipeline.SequenceResult
    """One sequence's numbers (modes that did not run are null)."""
    p = r.pairs
    gate_kept = {v: _num(float(np.mean(s)), 4) if len(s) else None for v, s in p.salient.items()}
    return {
        "name": r.name,
        "site": r.site,
        "length_m": _num(r.length_m, 3),
        "duration_s": _num(r.duration_s, 3),
        "ate_m": {m: _num(r.modes[m].ate.ate_m) if m in r.modes else None for m in ALL_MODES},
        "ate_causal_m": {m: _num(r.modes[m].ate_causal.ate_m) if m in r.modes else None for m in ALL_MODES},
        "lateral_steps": {m: {"final": step_summary(r.modes[m].ate), "published": step_summary(r.modes[m].ate_causal)}
                          for m in r.modes},
        "batch": {m: _batch_entry(r.modes[m].run.batch) for m in r.modes},
        "gpr_nees_mean": {m: _num(float(np.mean(r.modes[m].gpr_nees)), 4) for m in r.modes if r.modes[m].gpr_nees.size},
        "wheel_scale": {m: _num(r.modes[m].run.wheel_scale, 5) for m in r.modes},
        "wheel_scale_true": _num(r.wheel_scale_true, 5) if r.wheel_scale_true is not None else None,
        "matched_poses": {m: r.modes[m].ate.n_matched for m in r.modes},
        "gpr_observations": {m: r.modes[m].gpr_observations for m in r.modes},
        "gpr_used": {m: r.modes[m].run.counters.get("gpr_used", 0) for m in r.modes},
        "gpr_too_late": {m: r.modes[m].run.counters.get("gpr_too_late", 0) for m in r.modes},
        "resets": {m: r.modes[m].run.counters.get("resets", 0) for m in r.modes},
        "updates": {m: int(r.modes[m].run.causal_t_ns.size) for m in r.modes},
        "pairs": len(p),
        "pairs_labelled": int(np.sum(p.valid)),
        "pairs_never_emitted": int(np.sum(p.t_emit_ns < 0)),
        "pairs_without_direction": int(np.sum(p.sign == 0)),
        "gate_kept_fraction": gate_kept,
        "skipped_modes": dict(r.skipped),
        "dropped_csv_rows": r.dropped_rows,
    }


def _batch_entry(b) -> dict[str, Any] | None:  # noqa: ANN001 - gpr_fusion.batch.BatchResult or None
    if b is None:
        return None
    return {"iterations": b.iterations, "error_initial": _num(b.error_initial, 3),
            "error_final": _num(b.error_final, 3),
            "failure": b.failure}


def weighted_table(entries: Sequence[Mapping[str, Any]], key: str = "ate_m") -> dict[str, dict[str, float | None]]:
    """Weighted-ATE (eq. 7) per site and overall from sequence entries; null where any ATE is missing."""
    out: dict[str, dict[str, float | None]] = {}
    for group in [*_groups([e["site"] for e in entries]), OVERALL]:
        sel = [e for e in entries if group in (OVERALL, e["site"])]
        row: dict[str, float | None] = {}
        for mode in ALL_MODES:
            ates = [e[key].get(mode) for e in sel]
            ok = all(a is not None for a in ates) and all((e["length_m"] or 0) > 0 for e in sel)
            row[mode] = _num(weighted_ate(ates, [e["length_m"] for e in sel])) if ok and sel else None
        out[group] = row
    return out


def _pooled(results: Sequence) -> dict[str, np.ndarray]:
    c = np.concatenate
    pairs = [r.pairs for r in results]
    gates = [v for v in GATE_VARIANTS if all(v in p.salient for p in pairs)] if pairs else []
    return {
        "site": c([np.full(len(p), r.site, dtype=object) for r, p in zip(results, pairs, strict=True)]),
        "sequence": c([np.full(len(p), r.name, dtype=object) for r, p in zip(results, pairs, strict=True)]),
        "est": c([p.signed_m for p in pairs]),
        **{f"reader_{k}": c([p.reader_signed_m(k) for p in pairs]) for k in EXTRA_READERS},
        "true": c([p.true_m for p in pairs]),
        "wheel": c([p.wheel_m for p in pairs]),
        "valid": c([p.valid for p in pairs]).astype(bool),
        **{f"gate_{v}": c([p.salient[v] for p in pairs]).astype(bool) for v in gates},
    }


def displacement_table(results: Sequence) -> dict[str, dict[str, dict[str, float | int | None]]]:  # noqa: ANN001
    """Table I per site and overall (see the module doc); GPR columns only where the weights exist."""
    from gpr_training.odom.metrics import displacement_metrics
    from gpr_training.saliency.evaluation import table_one

    if not results:
        return {}
    d = _pooled(results)
    mask = d["valid"]
    gates = {k[5:]: v for k, v in d.items() if k.startswith("gate_")}
    have_gpr = bool(mask.any()) and bool(np.isfinite(d["est"][mask]).all())
    cells = table_one(d["est"], d["true"], d["site"], gates, mask=mask).cells if have_gpr else {}
    out: dict[str, dict[str, dict[str, float | int | None]]] = {}
    for group in [*_groups(d["site"].tolist()), OVERALL]:
        sel = mask & ((d["site"] == group) if group != OVERALL else True)
        row: dict[str, dict[str, float | int | None]] = {}
        if group in cells:
            for col, cell in cells[group].items():
                row["odomnet" if col == "all" else col] = {
                    "rmse_cm": _num(100.0 * cell.rmse_m, 4), "kept_fraction": _num(cell.kept_fraction, 4),
                    "n_pairs": cell.n_kept}
        for name in EXTRA_READERS:
            est = d[f"reader_{name}"]
            if not sel.any() or not np.isfinite(est[sel]).all():
                continue
            subsets = [(name, sel)] + ([("model_based_read", sel & (est != 0))] if name == "model_based" else [])
            for key, m in subsets:
                cell = displacement_metrics(est, d["true"], d["sequence"], mask=m) if m.any() else None
                row[key] = {"rmse_cm": _num(100.0 * cell.rmse_m, 4) if cell else None,
                            "kept_fraction": _num(float(m.sum() / sel.sum()), 4), "n_pairs": int(m.sum())}
        wheel = displacement_metrics(d["wheel"], d["true"], d["sequence"], mask=sel)
        row["wheel_encoder"] = {"rmse_cm": _num(100.0 * wheel.rmse_m, 4), "kept_fraction": 1.0 if sel.any() else None,
                                "n_pairs": int(sel.sum())}
        out[group] = row
    return out


MOVING_M = 0.05
"""Reading diagnostics: pairs whose true distance is at least this are moving."""
STANDING_M = 0.01
"""... and below this, standing."""


def reading_slope(est_m: np.ndarray, true_m: np.ndarray) -> float | None:
    """Least-squares slope of |estimate| on |truth| (with an intercept): 1 when a reader follows every change
    of speed, 0 when it reads a constant (its prior) whatever the speed."""
    from gpr_odom.velocity import least_squares_slope

    t = np.abs(np.asarray(true_m, dtype=np.float64))
    return _num(least_squares_slope(np.abs(np.asarray(est_m, dtype=np.float64)), t), 4) if t.size >= 2 else None


def reading_table(results: Sequence, *, gate_variant: str = "hvs") -> dict[str, dict[str, dict[str, Any]]]:  # noqa: ANN001
    """``odometry_reading``: per site and overall, per reader (``odomnet``, ``model_based``,
    ``wheel_encoder``): ``slope_all`` and ``slope_salient`` (`reading_slope` over the moving pairs, all /
    kept by the gate), ``standstill_mean_cm`` (mean |estimate| over the standing pairs) and the counts."""
    if not results:
        return {}
    d = _pooled(results)
    salient = d.get(f"gate_{gate_variant}")
    readers = {"odomnet": d["est"], **{k: d[f"reader_{k}"] for k in EXTRA_READERS}, "wheel_encoder": d["wheel"]}
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for group in [*_groups(d["site"].tolist()), OVERALL]:
        sel = d["valid"] & ((d["site"] == group) if group != OVERALL else True)
        true = np.abs(d["true"])
        moving, standing = sel & (true >= MOVING_M), sel & (true < STANDING_M)
        row: dict[str, dict[str, Any]] = {}
        for name, est in readers.items():
            if not sel.any() or not np.isfinite(est[sel]).all():
                continue
            kept = moving & salient if salient is not None else None
            row[name] = {
                "slope_all": reading_slope(est[moving], true[moving]),
                "slope_salient": reading_slope(est[kept], true[kept]) if kept is not None else None,
                "standstill_mean_cm": _num(100.0 * float(np.mean(np.abs(est[standing]))), 4) if standing.any()
                else None,
                "n_moving": int(moving.sum()), "n_salient_moving": int(kept.sum()) if kept is not None else None,
                "n_standing": int(standing.sum()),
            }
        out[group] = row
    return out


def nees_table(results: Sequence) -> dict[str, dict[str, dict[str, float | int | None]]]:  # noqa: ANN001
    """Per site and overall, per GPR mode: mean and median NEES of the fused GPR speeds, and their count."""
    out: dict[str, dict[str, dict[str, float | int | None]]] = {}
    for group in [*_groups([r.site for r in results]), OVERALL]:
        rows = {}
        for mode in GPR_MODES:
            nees = [r.modes[mode].gpr_nees for r in results
                    if mode in r.modes and (group == OVERALL or r.site == group)]
            pooled = np.concatenate(nees) if nees else np.zeros(0)
            rows[mode] = {"mean": _num(float(np.mean(pooled)), 4) if pooled.size else None,
                          "median": _num(float(np.median(pooled)), 4) if pooled.size else None,
                          "n": int(pooled.size)}
        out[group] = rows
    return out


def wheel_scale_table(entries: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Per site and overall: mean |error| [%] of the wheel's scale at the end of each run against the truth, for
    the wheel as read (``as_read``, scale 1) and each mode of `MODES`; empty without truth."""
    known = [e for e in entries if e.get("wheel_scale_true")]
    out: dict[str, dict[str, float | None]] = {}
    for group in ([*_groups([e["site"] for e in known]), OVERALL] if known else []):
        rows = [e for e in known if group == OVERALL or e["site"] == group]
        as_read = [abs(1.0 / e["wheel_scale_true"] - 1.0) for e in rows]
        out[group] = {"as_read": _num(100.0 * float(np.mean(as_read)), 3)}
        for mode in MODES:
            errs = [abs(e["wheel_scale"][mode] / e["wheel_scale_true"] - 1.0) for e in rows if mode in e["wheel_scale"]]
            out[group][mode] = _num(100.0 * float(np.mean(errs)), 3) if errs else None
    return out


def wheel_scale_line(doc: Mapping[str, Any]) -> str:
    """One line: how far the wheel's scale is from the truth at the end of each run, as read and as calibrated."""
    row = doc.get("wheel_scale_error_pct", {}).get(OVERALL)
    if not row:
        return ""
    modes = "; ".join(f"{SHORT_MODE_NAMES[m]} {row[m]:.2f} %" for m in MODES if row.get(m) is not None)
    return (f"The wheel's scale at the end of each run against the truth, mean |error|: as read {row['as_read']:.2f} "
            f"%; calibrated, {modes}.")


def nees_line(doc: Mapping[str, Any]) -> str:
    """One line: is the GPR variance calibrated (overall mean NEES near 1)?"""
    row = doc.get("gpr_nees", {}).get(OVERALL, {})
    parts = [f"{m} {row[m]['mean']:.2f} (median {row[m]['median']:.2f}, {row[m]['n']} speeds)"
             for m in GPR_MODES if row.get(m, {}).get("mean") is not None]
    if not parts:
        return ""
    return ("GPR speed variance against the final trajectory's forward speed, mean NEES (1 when calibrated): "
            + "; ".join(parts) + ".")


def bias_table(results: Sequence, *, gate_variant: str = "hvs") -> dict[str, dict[str, float | None]]:  # noqa: ANN001
    """Mean |per-sequence scale bias| [%] per site and overall: GPR and the wheel encoder, each on the salient
    pairs and on all pairs; and GPR's signed mean bias on the salient pairs with its standard error."""
    from gpr_training.odom.metrics import displacement_metrics

    if not results:
        return {}
    d = _pooled(results)
    salient = d.get(f"gate_{gate_variant}")
    out: dict[str, dict[str, float | None]] = {}
    for group in [*_groups(d["site"].tolist()), OVERALL]:
        sel = d["valid"] & ((d["site"] == group) if group != OVERALL else True)
        have_gpr = bool(sel.any()) and bool(np.isfinite(d["est"][sel]).all())

        def pct(est: np.ndarray, mask: np.ndarray) -> float | None:
            return _num(100.0 * displacement_metrics(est, d["true"], d["sequence"], mask=mask).mean_abs_bias, 4)

        gpr = (displacement_metrics(d["est"], d["true"], d["sequence"], mask=sel & salient)
               if have_gpr and salient is not None else None)
        per_seq = 100.0 * np.array(list(gpr.bias_by_sequence.values())) if gpr is not None else np.zeros(0)
        out[group] = {
            "gpr": _num(100.0 * gpr.mean_abs_bias, 4) if gpr is not None else None,
            "gpr_signed": _num(per_seq.mean(), 4) if per_seq.size else None,
            "gpr_signed_se": _num(per_seq.std(ddof=1) / np.sqrt(per_seq.size), 4) if per_seq.size > 1 else None,
            "wheel_encoder_salient_pairs": pct(d["wheel"], sel & salient) if salient is not None else None,
            "gpr_all_pairs": pct(d["est"], sel) if have_gpr else None,
            "wheel_encoder": pct(d["wheel"], sel),
        }
    return out


def reader_summary_lines(results: Sequence, *, gate_variant: str = "hvs") -> list[str]:  # noqa: ANN001
    """One line per site and overall of GPR-OdomNet's figures (the analyses' summary): Table I's RMSE over all
    pairs and over the gate's [cm], the slope on the salient moving pairs, and the mean |per-sequence scale bias|
    on the salient pairs [%] with the wheel encoder's on them in brackets."""
    rmse, slope = displacement_table(results), reading_table(results, gate_variant=gate_variant)
    bias = bias_table(results, gate_variant=gate_variant)
    return [f"  {group:8s} all {row['odomnet']['rmse_cm']:6.2f}  {gate_variant.upper()}-gated "
            f"{row[gate_variant]['rmse_cm']:5.2f}  slope {slope[group]['odomnet']['slope_salient']:.3f}  "
            f"scale bias {bias[group]['gpr']:5.2f} ({bias[group]['wheel_encoder_salient_pairs']:.2f})"
            for group, row in rmse.items()]


def classifier_table(results: Sequence) -> dict[str, dict[str, dict[str, float | int | None]]]:  # noqa: ANN001
    """Each gate's precision and recall per site and overall against the test pairs' labels
    (`gpr_training.saliency.labels.odom_error_labels` with the default `max_error_m`, on the odometry model
    evaluated here): ``{gate: {group: {"precision", "recall", "n_pairs", "salient_fraction"}}}``."""
    from gpr_training.saliency.config import SaliencyLabelConfig
    from gpr_training.saliency.evaluation import classifier_scores
    from gpr_training.saliency.labels import odom_error_labels

    if not results:
        return {}
    d = _pooled(results)
    mask = d["valid"] & np.isfinite(d["est"])
    if not mask.any():
        return {}
    labels, _ = odom_error_labels(np.abs(d["est"]), d["true"], mask, max_error_m=SaliencyLabelConfig().max_error_m)
    out: dict[str, dict[str, dict[str, float | int | None]]] = {}
    for gate in (k[5:] for k in d if k.startswith("gate_")):
        scores = classifier_scores(labels, d[f"gate_{gate}"], d["site"], mask=mask)
        out[gate] = {group: {"precision": _num(sc.precision, 4), "recall": _num(sc.recall, 4), "n_pairs": sc.n_pairs,
                             "salient_fraction": _num((sc.tp + sc.fn) / sc.n_pairs, 4) if sc.n_pairs else None}
                     for group, sc in scores.items()}
    return out


ORDER_MARGIN_M = 0.001
"""A mode is below another only when its Weighted-ATE is lower by at least this much [m], the tables'
resolution: smaller differences are ties, not an ordering."""


BOOTSTRAP_SAMPLES = 2000
INTERVAL = 0.90
"""Intervals over sequences: a seeded bootstrap (sequences drawn with replacement, within each site), 90 %."""
DIFFERENCES = (("continuous", "imu_we"), ("intermittent", "imu_we"), ("intermittent", "continuous"))


def _bootstrap(entries: Sequence[Mapping[str, Any]], key: str, modes: Sequence[str]) -> dict[str, np.ndarray]:
    """Per group, the Weighted-ATE of every mode on each bootstrap resample of the group's sequences
    (BOOTSTRAP_SAMPLES, len(modes)) (NaN where a mode's ATE is missing); ``overall`` resamples within each site,
    so every resample keeps the split's mix of sites."""
    rng = np.random.default_rng(0)
    sites = _groups([e["site"] for e in entries])
    ate = np.array([[np.nan if e[key].get(m) is None else e[key][m] for m in modes] for e in entries], float)
    length = np.array([e["length_m"] or 0.0 for e in entries], float)
    draws = {}
    for site in sites:
        idx = np.flatnonzero([e["site"] == site for e in entries])
        draws[site] = idx[rng.integers(0, idx.size, (BOOTSTRAP_SAMPLES, idx.size))]  # (S, n_site)
    out = {}
    for group in [*sites, OVERALL]:
        pick = np.concatenate([draws[s] for s in sites], axis=1) if group == OVERALL else draws[group]
        w = length[pick][:, :, None]  # (S, n, 1)
        out[group] = np.sum(w * ate[pick], axis=1) / np.sum(w, axis=1)
    return out


def intervals(entries: Sequence[Mapping[str, Any]], key: str = "ate_m") -> tuple[dict, dict]:
    """90 % bootstrap intervals over sequences: per group and mode, [low, high] of the Weighted-ATE; and per group,
    of the difference between two modes (``"a-b"``: a minus b, resampled together). Null where a mode is missing."""
    if not entries:
        return {}, {}
    lo_q, hi_q = 100 * (1 - INTERVAL) / 2, 100 * (1 + INTERVAL) / 2
    boot = _bootstrap(entries, key, ALL_MODES)

    def band(x: np.ndarray) -> list[float | None] | None:
        return None if not np.isfinite(x).all() else [_num(float(np.percentile(x, lo_q))),
                                                       _num(float(np.percentile(x, hi_q)))]

    col = {m: i for i, m in enumerate(ALL_MODES)}
    ate = {g: {m: band(b[:, col[m]]) for m in ALL_MODES} for g, b in boot.items()}
    diff = {g: {f"{a}-{c}": band(b[:, col[a]] - b[:, col[c]]) for a, c in DIFFERENCES} for g, b in boot.items()}
    return ate, diff


def gain_captured(weighted: Mapping[str, Mapping[str, float | None]]) -> dict[str, dict[str, float | None]]:
    """Per group and GPR mode, the share of the reachable gain it captured: (IMU+WE - mode) / (IMU+WE -
    oracle_gpr); None where a number is missing or the ceiling is not below IMU+WE."""
    out: dict[str, dict[str, float | None]] = {}
    for group, row in weighted.items():
        base, ceiling = row.get("imu_we"), row.get("oracle_gpr")
        reachable = None if base is None or ceiling is None else base - ceiling
        out[group] = {m: _num((base - row[m]) / reachable, 4)
                      if reachable is not None and reachable > 0 and row.get(m) is not None else None
                      for m in (*GPR_MODES, "oracle_gpr")}
    return out


def ordering(weighted: Mapping[str, Mapping[str, float | None]]) -> dict[str, dict[str, bool | None]]:
    """Per group: intermittent < continuous, continuous < IMU+WE (each by at least `ORDER_MARGIN_M`), and both
    (None where a number is missing)."""
    out = {}
    for group, row in weighted.items():
        i, c, w = row.get("intermittent"), row.get("continuous"), row.get("imu_we")
        a = None if i is None or c is None else i <= c - ORDER_MARGIN_M
        b = None if c is None or w is None else c <= w - ORDER_MARGIN_M
        out[group] = {"intermittent_below_continuous": a, "continuous_below_imu_we": b,
                      "holds": None if a is None or b is None else a and b}
    return out


def build_results(
    results: Sequence,  # gpr_eval.pipeline.SequenceResult
    *,
    config: Mapping[str, Any],
    data: Mapping[str, Any],
    timing: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The results.json document of an evaluation."""
    entries = [sequence_entry(r) for r in results]
    weighted = weighted_table(entries, "ate_m")
    interval, difference = intervals(entries, "ate_m")
    gate = str(config.get("gpr_eval", {}).get("gate_variant", "hvs"))
    models = {k: v for r in results for k, v in r.models.items()}
    thresholds = {k: _num(v) for r in results for k, v in r.thresholds.items()}
    return {
        "format": FORMAT,
        "data": dict(data),
        "models": {"ids": models, "thresholds": thresholds, "gate_variant": gate},
        "config": dict(config),
        "modes": list(MODES),
        "reference_modes": [m for m in REFERENCE_MODES if any(m in r.modes for r in results)],
        "sequences": entries,
        "weighted_ate_m": weighted,
        "weighted_ate_interval_m": interval,
        "weighted_ate_difference_interval_m": difference,
        "gain_captured": gain_captured(weighted),
        "weighted_ate_causal_m": weighted_table(entries, "ate_causal_m"),
        "ordering": ordering(weighted),
        "displacement_rmse_cm": displacement_table(results),
        "odometry_bias_pct": bias_table(results, gate_variant=gate),
        "gpr_nees": nees_table(results),
        "wheel_scale_error_pct": wheel_scale_table(entries),
        "odometry_reading": reading_table(results, gate_variant=gate),
        "classifier": classifier_table(results),
        "timing": dict(timing or {}),
    }


def write_results(doc: Mapping[str, Any], out_dir: Path) -> tuple[Path, Path]:
    """Write ``results.json`` and ``report.md`` into ``out_dir``; returns both paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / "results.json"
    json_path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    md_path = out_dir / "report.md"
    md_path.write_text(render_markdown(doc))
    return json_path, md_path


def load_results(path: Path) -> dict[str, Any]:
    """A results.json written by `write_results`, checked for its format."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{path}: not a readable results file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ResultsError(f"{path}: not a {FORMAT} document")
    return doc


# --------------------------------------------------------------------------- markdown


def _f(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def table_one_markdown(doc: Mapping[str, Any]) -> str:
    """Table I: displacement RMSE [cm], ours (kept fraction) beside the paper's."""
    table = doc.get("displacement_rmse_cm", {})
    groups = [g for g in table if g != OVERALL] + [OVERALL]
    head = "| Model | " + " | ".join(f"{g} ours | {g} paper" for g in groups) + " |"
    lines = [head, "|---|" + "---:|---:|" * len(groups)]
    keys = [k for k in TABLE_ONE_NAMES if k in ("odomnet", "wheel_encoder") or any(k in r for r in table.values())]
    for key in keys:
        cells = []
        for g in groups:
            c = table.get(g, {}).get(key)
            ours = "n/a" if c is None or c["rmse_cm"] is None else f"{c['rmse_cm']:.3f}"
            gated = key not in ("odomnet", "odomnet_paper", "model_based", "wheel_encoder")
            if c is not None and gated and c["kept_fraction"] is not None:
                ours += f" ({100 * c['kept_fraction']:.0f} %)"
            paper = PAPER_TABLE_ONE.get(key, {}).get(g)
            cells.append(f"{ours} | {_f(paper)}" if paper is not None else f"{ours} | —")
        lines.append(f"| {TABLE_ONE_NAMES[key]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_two_markdown(doc: Mapping[str, Any], key: str = "weighted_ate_m") -> str:
    """Table II: Weighted-ATE [m], ours beside the paper's (the paper's other methods: theirs only)."""
    table = doc.get(key, {})
    bands = doc.get("weighted_ate_interval_m", {}) if key == "weighted_ate_m" else {}
    groups = [g for g in table if g != OVERALL] + [OVERALL]
    head = "| Model | " + " | ".join(f"{g} ours | {g} paper" for g in groups) + " |"
    lines = [head, "|---|" + "---:|---:|" * len(groups)]

    def ours(g: str, name: str) -> str:
        band = bands.get(g, {}).get(name)
        return _f(table.get(g, {}).get(name)) + (f" [{_f(band[0])}, {_f(band[1])}]" if band else "")

    for name, row in PAPER_TABLE_TWO.items():
        label = TABLE_TWO_NAMES.get(name, name)
        cells = [f"{ours(g, name) if name in MODES else '—'} | {_f(row.get(g))}" for g in groups]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for name in REFERENCE_MODES:
        if any(table.get(g, {}).get(name) is not None for g in groups):
            lines.append(f"| {TABLE_TWO_NAMES[name]} | " + " | ".join(f"{ours(g, name)} | —" for g in groups) + " |")
    return "\n".join(lines)


def difference_sentence(doc: Mapping[str, Any], group: str) -> str:
    """The 90 % bootstrap intervals of the differences between the modes of one group, and whether each excludes 0."""
    diff = doc.get("weighted_ate_difference_interval_m", {}).get(group, {})
    parts = []
    for a, b in DIFFERENCES:
        band = diff.get(f"{a}-{b}")
        if band is None or None in band:
            continue
        verdict = "excludes 0" if band[0] > 0 or band[1] < 0 else "includes 0"
        parts.append(f"{SHORT_MODE_NAMES[a]} − {SHORT_MODE_NAMES[b]} [{band[0]:+.3f}, {band[1]:+.3f}] m ({verdict})")
    return ("90 % bootstrap intervals over the sequences: " + "; ".join(parts) + ".") if parts else ""


def gain_line(doc: Mapping[str, Any]) -> str:
    """One sentence: the share of the reachable gain (IMU+WE down to the exact-GPR ceiling) each GPR mode captured."""
    gain, weighted = doc.get("gain_captured", {}), doc.get("weighted_ate_m", {})
    overall = weighted.get(OVERALL, {})
    if overall.get("oracle_gpr") is None:
        return ""
    parts = []
    for group, row in gain.items():
        pct = {m: "n/a" if row.get(m) is None else f"{100 * row[m]:.0f} %".replace("-0 %", "0 %")
               for m in GPR_MODES}
        parts.append(f"{group} {pct['continuous']} / {pct['intermittent']}")
    wheel = overall.get("imu_we_exact_wheel")
    line = (f"Gain captured (continuous / intermittent), the share of the way from IMU+WE down to continuous fusion of "
            f"exact GPR distances ({_f(overall.get('imu_we'))} m to {_f(overall.get('oracle_gpr'))} m overall): "
            + "; ".join(parts) + ".")
    if wheel is not None:
        line += (f" A wheel reading the true forward speed would give {_f(wheel)} m: below that no forward-speed "
                 "sensor takes IMU+WE; the rest is heading and estimator error.")
    return line


def above_imu_we_line(doc: Mapping[str, Any]) -> str:
    """One sentence: per GPR mode and the exact-GPR ceiling, on how many sequences the final trajectory's ATE is above
    IMU+WE's, and by how much at most."""
    parts = []
    for mode, name in (*((m, SHORT_MODE_NAMES[m]) for m in GPR_MODES), ("oracle_gpr", "exact GPR (the ceiling)")):
        pairs = [(e["ate_m"].get(mode), e["ate_m"].get("imu_we")) for e in doc.get("sequences", [])]
        pairs = [(a, b) for a, b in pairs if a is not None and b]
        if not pairs:
            continue
        above = [100.0 * (a / b - 1.0) for a, b in pairs if a > b]
        worst = f" (by at most {max(above):.1f} %)" if above else ""
        parts.append(f"{name} on {len(above)} of {len(pairs)}{worst}")
    if not parts:
        return ""
    return "Sequences whose final ATE is above IMU+WE's: " + "; ".join(parts) + "."


def ordering_paragraphs(doc: Mapping[str, Any]) -> list[str]:
    """One paragraph per group: does intermittent < continuous < IMU+WE hold, and the figures behind it."""
    weighted, order = doc.get("weighted_ate_m", {}), doc.get("ordering", {})
    disp, bias = doc.get("displacement_rmse_cm", {}), doc.get("odometry_bias_pct", {})
    gate = doc.get("models", {}).get("gate_variant", "hvs")
    out = []
    for group, o in order.items():
        w = weighted.get(group, {})
        figures = (f"IMU+WE {_f(w.get('imu_we'))} m, continuous {_f(w.get('continuous'))} m, "
                   f"intermittent {_f(w.get('intermittent'))} m")
        spread = difference_sentence(doc, group)
        spread = f" {spread}" if spread else ""
        if o["holds"] is None:
            out.append(f"**{group}**: not decided ({figures}): a mode is missing.")
            continue
        if o["holds"]:
            out.append(f"**{group}**: the ordering holds ({figures}).{spread}")
            continue
        d, b = disp.get(group, {}), bias.get(group, {})
        all_c, kept_c, wheel_c = (d.get(k, {}).get("rmse_cm") for k in ("odomnet", gate, "wheel_encoder"))
        kept = d.get(gate, {}).get("kept_fraction")
        facts = (f"The {gate.upper()} gate keeps {_f(None if kept is None else 100 * kept, 0)} % of the pairs; GPR's "
                 f"displacement RMSE is {_f(kept_c, 2)} cm on them against {_f(all_c, 2)} cm on all pairs (wheel "
                 f"encoder {_f(wheel_c, 2)} cm); GPR's mean |scale bias| is {_f(b.get('gpr'), 2)} % on the kept "
                 f"pairs (the encoder's {_f(b.get('wheel_encoder_salient_pairs'), 2)} % on them) and "
                 f"{_f(b.get('gpr_all_pairs'), 2)} % on all (the encoder's {_f(b.get('wheel_encoder'), 2)} %).")
        why = []
        gb_kept, gb_all, wb = b.get("gpr"), b.get("gpr_all_pairs"), b.get("wheel_encoder")
        if gb_all is not None and wb is not None and gb_all >= wb:
            why.append("on all pairs, the ones continuous fusion uses, GPR's scale bias is not below the encoder's, so "
                       "fusing them cannot be expected to cut the encoder's drift")
        if not o["intermittent_below_continuous"]:
            if kept_c is not None and all_c is not None and kept_c >= all_c:
                why.append("the gate does not keep the more accurate pairs here")
            elif gb_kept is not None and gb_all is not None and gb_kept > gb_all:
                why.append("the kept pairs are more accurate pair by pair but more biased in scale")
            else:
                why.append("the gate keeps more accurate pairs, but fewer GPR factors weigh less against the encoder "
                           "in the smoother (a hypothesis: compare gpr_used per sequence in results.json)")
        if not o["continuous_below_imu_we"] and not (gb_all is not None and wb is not None and gb_all >= wb):
            why.append("GPR's per-pair errors at the variance it reports outweigh its smaller bias (a hypothesis: "
                       "check the variance model and gpr_sigma_scale)")
        out.append(f"**{group}**: the ordering fails ({figures}).{spread} {facts} Possible reasons: " + "; ".join(why)
                   + ".")
    return out


def classifier_markdown(doc: Mapping[str, Any]) -> str:
    """Precision / recall of every gate per site and overall (empty without gates)."""
    table = doc.get("classifier", {})
    if not table:
        return ""
    gates = [g for g in GATE_VARIANTS if g in table]
    groups = list(table[gates[0]])
    lines = ["| gate | " + " | ".join(f"{g} P / R" for g in groups) + " |", "|---|" + "---:|" * len(groups)]
    for gate in gates:
        cells = [f"{_f(table[gate][g]['precision'], 2)} / {_f(table[gate][g]['recall'], 2)}" for g in groups]
        lines.append(f"| {gate.upper()} | " + " | ".join(cells) + " |")
    share = " | ".join(_f(None if (f := table[gates[0]][g]["salient_fraction"]) is None else 100 * f, 0) + " %"
                       for g in groups)
    lines.append(f"| (salient by the label rule) | {share} |")
    return "\n".join(lines)


def bias_markdown(doc: Mapping[str, Any]) -> str:
    """Mean |per-sequence scale bias| of GPR and of the wheel encoder, on the salient pairs and on all pairs."""
    keys = ("gpr", "wheel_encoder_salient_pairs", "gpr_all_pairs", "wheel_encoder")
    lines = ["| group | GPR, salient pairs | wheel encoder, salient pairs | GPR, all pairs | wheel encoder, all pairs"
             " |", "|---|---:|---:|---:|---:|"]
    lines += [f"| {g} | " + " | ".join(_f(b.get(k), 2) for k in keys) + " |"
              for g, b in doc.get("odometry_bias_pct", {}).items()]
    return "\n".join(lines)


READER_NAMES = {"odomnet": "GPR-OdomNet", "odomnet_paper": "GPR-OdomNet (paper architecture)",
                "model_based": "model-based reader", "wheel_encoder": "wheel encoder"}


def reading_markdown(doc: Mapping[str, Any]) -> str:
    """Does each reader follow the speed? Slopes over moving pairs and the standstill mean, per group."""
    table = doc.get("odometry_reading", {})
    if not table:
        return ""
    lines = ["| group | reader | slope, all moving pairs | slope, salient moving pairs | standstill mean [cm] |",
             "|---|---|---:|---:|---:|"]
    for g, row in table.items():
        for name, r in row.items():
            lines.append(f"| {g} | {READER_NAMES.get(name, name)} | {_f(r['slope_all'], 2)} | "
                         f"{_f(r['slope_salient'], 2)} | {_f(r['standstill_mean_cm'], 2)} |")
    return "\n".join(lines)


def online_markdown(doc: Mapping[str, Any]) -> str:
    """The online check's table (empty without one)."""
    online = doc.get("online")
    if not online:
        return ""
    lines = ["| sequence | mode | replay rate | ATE online [m] | ATE offline [m] | difference | within 5 % |",
             "|---|---|---:|---:|---:|---:|---|"]
    for o in online:
        if o.get("error"):
            lines.append(f"| {o['sequence']} | {o['mode']} | {o.get('rate', 1):g}x | failed: {o['error']} | | | no |")
            continue
        diff = o.get("relative_difference")
        lines.append(f"| {o['sequence']} | {o['mode']} | {o['rate']:g}x | {_f(o.get('ate_m_online'))} | "
                     f"{_f(o.get('ate_m_offline'))} | {_f(None if diff is None else 100 * diff, 1)} % | "
                     f"{'yes' if o.get('within_5pct') else 'no'} |")
    lines += [f"\nWarning ({o['sequence']}, {o['mode']}): {o['warning']}." for o in online if o.get("warning")]
    return "\n".join(lines)


def steps_line(doc: Mapping[str, Any]) -> str:
    """One line: lateral steps over 10 cm per trajectory kind, and where final is worse than published."""
    counts = {"final": [0, 0.0], "published": [0, 0.0]}
    worse, runs = 0, 0
    for e in doc.get("sequences", []):
        for mode, kinds in e.get("lateral_steps", {}).items():
            if mode not in MODES:  # the ceilings are references, not the system's trajectories
                continue
            for kind, summary in kinds.items():
                counts[kind][0] += summary["steps_over_10cm"]
                counts[kind][1] = max(counts[kind][1], summary["max_lateral_step_m"] or 0.0)
            final, published = e["ate_m"].get(mode), e["ate_causal_m"].get(mode)
            if final is not None and published is not None:
                runs += 1
                worse += final > published
    if not runs:
        return ""
    return (f"Lateral steps over 10 cm between consecutive total-station stamps (a cart does not move sideways), "
            f"all sequences and modes: final trajectory {counts['final'][0]} (largest step "
            f"{counts['final'][1]:.3f} m), as published {counts['published'][0]} (largest {counts['published'][1]:.3f} "
            f"m). The final trajectory's ATE is above the published one's in {worse} of {runs} runs.")


def timing_line(doc: Mapping[str, Any]) -> str:
    timing = doc.get("timing", {})
    if timing.get("real_time_factor") is None:
        return ""
    return (f"Offline pipeline: {timing.get('data_s', 0):.0f} s of data in {timing.get('wall_s', 0):.1f} s "
            f"({timing['real_time_factor']:.1f}x real time, {timing.get('jobs', 1)} worker(s)"
            + (f"; {timing['real_time_factor_per_core']:.1f}x per core of CPU time)."
               if timing.get("real_time_factor_per_core") else ")."))


def sweep_crossing(sweep: Sequence[Mapping[str, Any]], mode: str = "intermittent") -> dict[str, Any] | None:
    """The first wheel setting of the sweep where ``mode`` beats IMU+WE overall by at least `ORDER_MARGIN_M`
    (``radius_error``, ``slips_per_min``), and its margin at the worst setting (``worst_ratio``: mode / IMU+WE);
    None without a sweep."""
    if not sweep:
        return None
    first = None
    for row in sweep:
        w = row["weighted_ate_m"][OVERALL]
        if first is None and None not in (w[mode], w["imu_we"]) and w[mode] <= w["imu_we"] - ORDER_MARGIN_M:
            first = row
    worst = sweep[-1]["weighted_ate_m"][OVERALL]
    ratio = None if None in (worst[mode], worst["imu_we"]) else _num(worst[mode] / worst["imu_we"], 4)
    return {"radius_error": None if first is None else first["radius_error"],
            "slips_per_min": None if first is None else first["slips_per_min"], "worst_ratio": ratio}


def sweep_markdown(doc: Mapping[str, Any]) -> str:
    """The wheel sweep: overall Weighted-ATE per setting and mode, and where intermittent fusion starts to pay."""
    sweep = doc.get("sweep") or []
    if not sweep:
        return ""
    modes = [m for m in ("imu_we", "continuous", "intermittent", "oracle_gpr")
             if m in sweep[0]["weighted_ate_m"][OVERALL]]
    names = {**TABLE_TWO_NAMES, "oracle_gpr": "exact GPR (ceiling)"}
    lines = ["| wheel radius error | slips per minute | " + " | ".join(names[m] for m in modes) + " |",
             "|---:|---:|" + "---:|" * len(modes)]
    for row in sweep:
        w = row["weighted_ate_m"][OVERALL]
        lines.append(f"| {100 * row['radius_error']:.1f} % | {row['slips_per_min']:g} | "
                     + " | ".join(_f(w.get(m)) for m in modes) + " |")
    cross = sweep_crossing(sweep)
    if cross is not None:
        at = next((r for r in sweep if r["radius_error"] == cross["radius_error"]
                   and r["slips_per_min"] == cross["slips_per_min"]), None)
        if at is None:
            where = "never, over the settings swept"
        else:
            w = at["weighted_ate_m"][OVERALL]
            where = (f"from a {100 * cross['radius_error']:.1f} % radius error and {cross['slips_per_min']:g} slips "
                     f"per minute on ({_f(w['intermittent'])} against {_f(w['imu_we'])} m there)")
        worst = sweep[-1]["weighted_ate_m"][OVERALL]
        lines += ["", f"Intermittent fusion beats IMU+WE overall (by at least {1000 * ORDER_MARGIN_M:g} mm) {where}; "
                      f"at the worst wheel it is {_f(cross['worst_ratio'], 3)} x IMU+WE ({_f(worst['intermittent'])} "
                      f"against {_f(worst['imu_we'])} m; exact GPR {_f(worst.get('oracle_gpr'))} m)."]
    return "\n".join(lines)


def _data_note(doc: Mapping[str, Any]) -> str:
    data = doc.get("data", {})
    return (f"Data: {len(doc.get('sequences', []))} sequences ({data.get('source', 'folders')}). "
            + ("**These are synthetic CMU-GPR sequences from the project's generator, not the real CMU-GPR data set "
               "the paper used: the paper's columns are there for orientation, not for a like-for-like comparison.**"
               if data.get("synthetic", True) else "**The paper's columns come from its own runs on CMU-GPR.**"))


def _section(title: str, *body: str) -> list[str]:
    return [title, "", *[b + "\n" for b in body if b]]


def render_markdown(doc: Mapping[str, Any]) -> str:
    """The report: data, Table I, Table II (final and as published), ordering, bias, per sequence."""
    models = doc.get("models", {})
    lines = [
        "# gpr-loc evaluation",
        "",
        _data_note(doc),
        "",
        "Models: " + (", ".join(f"{k} `{v}`" for k, v in models.get("ids", {}).items()) or "none (IMU+WE only)")
        + (f"; gate thresholds {models.get('thresholds')}" if models.get("thresholds") else "") + ".",
        "",
        *_section("## Table I: RMSE of displacement estimation [cm]",
                  "Signed displacement between the two window stamps of every labelled pair against the total "
                  "station; a gate's row is over the pairs it keeps (in brackets: the fraction kept).",
                  table_one_markdown(doc)),
        *_section("## The gates against the test labels: precision / recall", classifier_markdown(doc)),
        *_section("## Table II: Weighted-ATE [m]",
                  "ATE per trajectory after SE(3) alignment to the total-station track (final trajectory: the batch "
                  "solve of every factor of the run), "
                  "weighted by trajectory length (paper eq. 7).",
                  table_two_markdown(doc, "weighted_ate_m"), gain_line(doc), above_imu_we_line(doc),
                  "As published at each update (what `/odometry` carries; the paper columns repeat its Table II):",
                  table_two_markdown(doc, "weighted_ate_causal_m"), steps_line(doc), nees_line(doc),
                  wheel_scale_line(doc)),
        *_section("## Does intermittent < continuous < IMU+WE hold?", *ordering_paragraphs(doc)),
        *(_section("## When GPR pays off: the wheel sweep (overall Weighted-ATE [m])", sweep_markdown(doc))
          if doc.get("sweep") else []),
        *_section("## Odometry scale bias [%] (mean |per-sequence bias|)", bias_markdown(doc)),
        *_section("## Does the odometry read the speed?",
                  f"Least-squares slope of |estimate| on |truth| over the moving pairs (truth >= {MOVING_M * 100:.0f} "
                  f"cm; 1 = follows every change of speed), and the mean |estimate| over the standing pairs (truth < "
                  f"{STANDING_M * 100:.0f} cm). Salient: kept by the gate.", reading_markdown(doc)),
        "## Per sequence: ATE [m] (final / as published)",
        "",
        "| sequence | site | length [m] | " + " | ".join(MODES) + " | GPR factors used (cont. / int.) |",
        "|---|---|---:|" + "---:|" * len(MODES) + "---:|",
    ]
    for e in doc.get("sequences", []):
        ates = " | ".join(f"{_f(e['ate_m'][m])} / {_f(e['ate_causal_m'][m])}" for m in MODES)
        used = e.get("gpr_used", {})
        lines.append(f"| {e['name']} | {e['site']} | {_f(e['length_m'], 1)} | {ates} | "
                     f"{used.get('continuous', 'n/a')} / {used.get('intermittent', 'n/a')} |")
    if doc.get("online"):
        lines += ["", "## Online check: the node graph vs the offline pipeline (published trajectory)", "",
                  online_markdown(doc)]
    if timing_line(doc):
        lines += ["", timing_line(doc)]
    plots = doc.get("plots")
    if plots:
        lines += ["", "Plots: " + ", ".join(f"`{p}`" for p in plots)]
    return "\n".join(lines) + "\n"


def readme_markdown(doc: Mapping[str, Any], *, command: str, image: str | None = None) -> str:
    """The README's results section (between its markers): what `command` measured, Tables I and II,
    the gates' precision/recall, the ordering, the bias table, the online check, one trajectory plot."""
    lines = [
        f"Written by `{command}` from its `results.json`; do not edit by hand. {_data_note(doc)}",
        "",
        *_section("**Table I: RMSE of displacement per pair [cm]** (in brackets: the fraction of pairs a gate keeps)",
                  table_one_markdown(doc)),
        *_section("**The gates against the test labels** (precision / recall; label: OdomNet's error below the "
                  "saliency label threshold)", classifier_markdown(doc)),
        *_section("**Table II: Weighted-ATE [m]** (final trajectory: the batch solve of every factor of the run)",
                  table_two_markdown(doc), gain_line(doc), above_imu_we_line(doc)),
        *_section("**As published at each update** (what `/odometry` carries)",
                  table_two_markdown(doc, "weighted_ate_causal_m"), steps_line(doc), nees_line(doc),
                  wheel_scale_line(doc)),
        *_section("**Does intermittent < continuous < IMU+WE hold?**", *ordering_paragraphs(doc)),
        *_section("**Odometry scale bias [%]** (mean |per-sequence bias|)", bias_markdown(doc)),
        *_section("**Does the odometry read the speed?** (slope of |estimate| on |truth| over moving pairs; "
                  "standstill: mean |estimate| where the cart stands)", reading_markdown(doc)),
    ]
    if doc.get("online"):
        lines += _section("**Online check** (the launched node graph replaying the bag vs the offline pipeline)",
                          online_markdown(doc))
    if timing_line(doc):
        lines += [timing_line(doc), ""]
    if image:
        lines += [f"![trajectories of the three modes against the total station]({image})", ""]
    return "\n".join(lines).rstrip() + "\n"
