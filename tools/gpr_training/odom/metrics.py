"""Odometry metrics over pair intervals: per-pair error and per-sequence scale bias.

For estimated and true signed displacements over the same intervals (GPR odometry, or the
wheel encoder over the GPR pairs' intervals), grouped by sequence:

- ``rmse_m``: RMSE over all pairs, sqrt(mean((est - true)^2)).
- per-sequence scale bias: ``b_s = sum(sign(true) * est) / sum(|true|) - 1`` over the
  sequence's pairs (the pair intervals tile the track, so this is the relative error of the
  distance travelled; the sign makes backward passes add up instead of cancelling).
- ``mean_abs_bias``: mean of |b_s| over the sequences (fraction; x100 for %).
- ``rmse_debiased_m``: RMSE once each sequence's bias is removed, ``est / (1 + b_s) - true``:
  the per-pair noise that is left.

`odometry_report` gives all four for GPR and the wheel encoder on all pairs and on the
salient ones, the comparison `gpr-loc evaluate` prints per site and overall.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from gpr_training.errors import TrainingInputError


@dataclass(frozen=True)
class DisplacementMetrics:
    """Metrics of one estimator on one set of pairs (lengths in m, biases as fractions)."""

    n_pairs: int
    n_sequences: int
    rmse_m: float
    mean_abs_bias: float
    rmse_debiased_m: float
    bias_by_sequence: dict[str, float] = field(default_factory=dict)

    def as_row(self) -> dict[str, float]:
        """The printed figures: n, RMSE [cm], mean |bias| [%], debiased RMSE [cm]."""
        return {
            "n_pairs": self.n_pairs,
            "rmse_cm": 100.0 * self.rmse_m,
            "mean_abs_bias_pct": 100.0 * self.mean_abs_bias,
            "rmse_debiased_cm": 100.0 * self.rmse_debiased_m,
        }


def _as_1d(name: str, x: np.ndarray, n: int | None) -> np.ndarray:
    a = np.asarray(x)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        raise TrainingInputError(f"{name}: expected shape ({n if n is not None else 'N'},), got {a.shape}")
    return a


def displacement_metrics(
    est_m: np.ndarray,
    true_m: np.ndarray,
    sequence: Sequence[str] | np.ndarray,
    *,
    mask: np.ndarray | None = None,
) -> DisplacementMetrics:
    """Metrics of estimated vs true signed displacements (N,) [m], sequence names (N,), over ``mask``.

    Non-finite values inside the mask are an error (leave unlabelled pairs out with the mask).
    A sequence whose true distances sum to 0 has no bias and is left out of the bias figures.
    With no pair selected every figure is NaN.
    """
    true = _as_1d("true_m", true_m, None).astype(np.float64)
    est = _as_1d("est_m", est_m, true.size).astype(np.float64)
    seq = _as_1d("sequence", np.asarray(sequence, dtype=object), true.size)
    keep = np.ones(true.size, bool) if mask is None else _as_1d("mask", mask, true.size).astype(bool)
    est, true, seq = est[keep], true[keep], seq[keep]
    if not (np.isfinite(est).all() and np.isfinite(true).all()):
        raise TrainingInputError("displacement_metrics: non-finite estimate or truth among the selected pairs")
    if true.size == 0:
        return DisplacementMetrics(0, 0, float("nan"), float("nan"), float("nan"))
    names = sorted(set(seq.tolist()))
    bias: dict[str, float] = {}
    debiased = np.full(true.size, np.nan)
    for name in names:
        sel = seq == name
        total = float(np.abs(true[sel]).sum())
        if total <= 0.0:
            continue
        b = float(np.sum(np.sign(true[sel]) * est[sel]) / total - 1.0)
        bias[name] = b
        if 1.0 + b > 0.0:
            debiased[sel] = est[sel] / (1.0 + b)
    ok = np.isfinite(debiased)
    return DisplacementMetrics(
        n_pairs=int(true.size),
        n_sequences=len(names),
        rmse_m=float(np.sqrt(np.mean((est - true) ** 2))),
        mean_abs_bias=float(np.mean(np.abs(list(bias.values())))) if bias else float("nan"),
        rmse_debiased_m=float(np.sqrt(np.mean((debiased[ok] - true[ok]) ** 2))) if ok.any() else float("nan"),
        bias_by_sequence=bias,
    )


def odometry_report(
    true_m: np.ndarray,
    gpr_m: np.ndarray,
    wheel_m: np.ndarray,
    sequence: Sequence[str] | np.ndarray,
    *,
    salient: np.ndarray | None = None,
    mask: np.ndarray | None = None,
) -> dict[str, dict[str, DisplacementMetrics]]:
    """``{"all": {"gpr": m, "wheel": m}, "salient": {...}}`` over the pairs of ``mask`` (default all).

    All arrays (N,): true, GPR and wheel signed displacements [m] over the same pair intervals,
    sequence names, the gate decision ``salient`` (bool; without it "salient" is left out).
    """
    n = _as_1d("true_m", true_m, None).size
    base = np.ones(n, bool) if mask is None else _as_1d("mask", mask, n).astype(bool)
    subsets: Mapping[str, np.ndarray] = {"all": base}
    if salient is not None:
        subsets = {"all": base, "salient": base & _as_1d("salient", salient, n).astype(bool)}
    return {
        name: {
            "gpr": displacement_metrics(gpr_m, true_m, sequence, mask=sel),
            "wheel": displacement_metrics(wheel_m, true_m, sequence, mask=sel),
        }
        for name, sel in subsets.items()
    }
