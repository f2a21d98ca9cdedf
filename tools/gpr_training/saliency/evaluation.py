"""The paper's Table I and the classifier's precision and recall, as pure functions.

Table I: displacement RMSE per site and overall for GPR-OdomNet on all pairs and on the pairs
each gate (HVS, HV, HS, VS) keeps, with the fraction kept::

    RMSE = sqrt(mean((d_est - d_true)^2)) over the selected pairs

The caller chooses what ``d_est`` and ``d_true`` are; `gpr-loc train saliency --report` uses
the signed displacements of `gpr_training.odom.metrics` (the network's distance with the wheel
encoder's sign, against the total-station label), the figures `gpr-loc evaluate` prints.

Classifier scores compare a gate's decisions with the labels (positive = salient):
precision = TP / (TP + FP), recall = TP / (TP + FN), per site and overall.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from gpr_training.errors import TrainingInputError

OVERALL = "overall"


def _vector(name: str, x: np.ndarray, n: int | None) -> np.ndarray:
    a = np.asarray(x)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        raise TrainingInputError(f"{name}: expected shape ({n if n is not None else 'N'},), got {a.shape}")
    return a


def _groups(site: np.ndarray, base: np.ndarray) -> dict[str, np.ndarray]:
    out = {name: base & (site == name) for name in sorted(set(site[base].tolist()))}
    out[OVERALL] = base
    return out


@dataclass(frozen=True)
class GatedRmse:
    """RMSE [m] on the pairs a gate keeps, out of ``n_pairs``."""

    n_pairs: int
    n_kept: int
    rmse_m: float

    @property
    def kept_fraction(self) -> float:
        return self.n_kept / self.n_pairs if self.n_pairs else float("nan")


@dataclass(frozen=True)
class TableOne:
    """``cells[group][column]``: group a site or ``"overall"``; column ``"all"`` or a gate's name."""

    columns: tuple[str, ...]
    cells: dict[str, dict[str, GatedRmse]]

    @property
    def groups(self) -> tuple[str, ...]:
        return tuple(self.cells)

    def as_rows(self) -> list[dict[str, float | str]]:
        """Plain rows (for JSON): group, n, RMSE [cm] of every column, kept fraction of every gate."""
        rows = []
        for group, cols in self.cells.items():
            row: dict[str, float | str] = {"group": group, "n_pairs": cols["all"].n_pairs}
            for name, cell in cols.items():
                row[f"rmse_{name}_cm"] = 100.0 * cell.rmse_m
                if name != "all":
                    row[f"kept_{name}"] = cell.kept_fraction
            rows.append(row)
        return rows


def table_one(
    est_m: np.ndarray,
    true_m: np.ndarray,
    site: Sequence[str] | np.ndarray,
    decisions: Mapping[str, np.ndarray],
    *,
    mask: np.ndarray | None = None,
) -> TableOne:
    """Table I over N pairs: est_m, true_m (N,) [m], site (N,) names, decisions {gate: (N,) bool}.

    ``mask`` (N,) bool selects the pairs with a label (default: all); non-finite values inside
    it are an error. A gate that keeps no pair of a group has RMSE NaN there.
    """
    true = _vector("true_m", true_m, None).astype(np.float64)
    n = true.size
    est = _vector("est_m", est_m, n).astype(np.float64)
    sites = _vector("site", np.asarray(site, dtype=object), n)
    base = np.ones(n, bool) if mask is None else _vector("mask", mask, n).astype(bool)
    if not (np.isfinite(est[base]).all() and np.isfinite(true[base]).all()):
        raise TrainingInputError("table_one: non-finite estimate or truth among the selected pairs")
    gates = {name: _vector(f"decisions[{name!r}]", d, n).astype(bool) for name, d in decisions.items()}
    if "all" in gates:
        raise TrainingInputError("table_one: 'all' is the ungated column, not a gate name")
    sq = np.where(base, est - true, 0.0) ** 2
    cells: dict[str, dict[str, GatedRmse]] = {}
    for group, sel in _groups(sites, base).items():
        row = {"all": _cell(sq, sel, sel)}
        for name, keep in gates.items():
            row[name] = _cell(sq, sel, sel & keep)
        cells[group] = row
    return TableOne(columns=("all", *gates), cells=cells)


def _cell(sq: np.ndarray, group: np.ndarray, kept: np.ndarray) -> GatedRmse:
    n_kept = int(kept.sum())
    rmse = float(np.sqrt(np.mean(sq[kept]))) if n_kept else float("nan")
    return GatedRmse(n_pairs=int(group.sum()), n_kept=n_kept, rmse_m=rmse)


def format_table_one(
    table: TableOne, *, title: str = "Table I: displacement RMSE [cm] (fraction of pairs kept)"
) -> str:
    """The table as aligned text, one line per site and overall."""
    gates = [c for c in table.columns if c != "all"]
    head = f"{'site':<9}{'pairs':>7}{'all':>9}" + "".join(f"{g.upper():>16}" for g in gates)
    lines = [title, head, "-" * len(head)]
    for group, cols in table.cells.items():
        text = f"{group:<9}{cols['all'].n_pairs:>7d}{100 * cols['all'].rmse_m:>9.2f}"
        for g in gates:
            c = cols[g]
            text += f"{100 * c.rmse_m:>9.2f} ({c.kept_fraction:4.2f})"
        lines.append(text)
    return "\n".join(lines)


@dataclass(frozen=True)
class ClassifierScores:
    """Confusion counts of a gate against labels (positive = salient)."""

    tp: int
    fp: int
    fn: int
    tn: int

    @property
    def n_pairs(self) -> int:
        return self.tp + self.fp + self.fn + self.tn

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else float("nan")

    @property
    def accuracy(self) -> float:
        return (self.tp + self.tn) / self.n_pairs if self.n_pairs else float("nan")

    def as_row(self) -> dict[str, float]:
        return {
            "n_pairs": self.n_pairs,
            "precision": self.precision,
            "recall": self.recall,
            "accuracy": self.accuracy,
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "tn": self.tn,
        }


def classifier_scores(
    salient_true: np.ndarray,
    salient_pred: np.ndarray,
    site: Sequence[str] | np.ndarray,
    *,
    mask: np.ndarray | None = None,
) -> dict[str, ClassifierScores]:
    """Per site (sorted) and ``"overall"``: a gate's decisions (N,) bool against the labels (N,) bool."""
    lab = _vector("salient_true", salient_true, None).astype(bool)
    n = lab.size
    pred = _vector("salient_pred", salient_pred, n).astype(bool)
    sites = _vector("site", np.asarray(site, dtype=object), n)
    base = np.ones(n, bool) if mask is None else _vector("mask", mask, n).astype(bool)
    out = {}
    for group, sel in _groups(sites, base).items():
        out[group] = ClassifierScores(
            tp=int((sel & lab & pred).sum()),
            fp=int((sel & ~lab & pred).sum()),
            fn=int((sel & lab & ~pred).sum()),
            tn=int((sel & ~lab & ~pred).sum()),
        )
    return out


def format_classifier_scores(scores: Mapping[str, Mapping[str, ClassifierScores]]) -> str:
    """``{gate: classifier_scores(...)}`` as text: precision / recall per site and overall."""
    gates = list(scores)
    groups = list(next(iter(scores.values()))) if scores else []
    head = f"{'site':<9}" + "".join(f"{g.upper() + ' P / R':>18}" for g in gates)
    lines = ["Classifier precision / recall against the test labels", head, "-" * len(head)]
    for group in groups:
        text = f"{group:<9}"
        for g in gates:
            s = scores[g][group]
            text += f"{s.precision:>11.2f} / {s.recall:4.2f}"
        lines.append(text)
    return "\n".join(lines)
