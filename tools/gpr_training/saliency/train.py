"""Training HVS-Net and its ablations on computed labels; the decision threshold for the downstream goal.

1. Odometry estimates on pairs the odometry model did not train on (`gpr_training.saliency.labels`):
   `held_out_estimates` (the shipped model on its own validation pairs: the same split as
   `gpr_training.odom.train.assemble`, read from its manifest) or `crossfit_estimates` (K odometry
   models trained with `gpr_training.odom.train.train_odomnet`, each predicting the fold it left out).
2. `build_set`: the labelled pairs of every sequence, split by sequence: the last
   ``val_sequences_per_site`` sequences of every site (by name, i.e. by seed) are validation
   sequences, so validation measures the gate on ground it has never seen.
3. `train_hvsnet`: binary cross-entropy weighted to balance the classes of the training pairs,
   AdamW with cosine decay, two augmentations that keep the label (time reversal: both windows
   mirrored along the track and swapped, the same ground passed backwards; mirroring: both
   windows mirrored, mirrored ground), the epoch with the lowest validation loss kept, early
   stopping, a wall-time budget.
4. `choose_threshold`: the decision threshold on the validation pairs for the downstream goal:
   the lowest mean over sites of ``RMSE(kept) / RMSE(all)`` of the odometry error, keeping at
   least ``min_keep_fraction`` of all pairs and ``min_site_keep_fraction`` of every site's.

`gpr-loc train saliency` (tools/gpr_loc/commands/train_saliency.py) loads the data, calls these
for every variant and writes the weights with their manifests.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gpr_common.nn import mirror_pair
from gpr_saliency.config import HvsModelConfig
from gpr_saliency.model import HvsNet, parameter_count
from gpr_training.epochs import EpochRun
from gpr_training.errors import LabelError
from gpr_training.odom.train import pair_batch, pick_device
from gpr_training.saliency.config import SaliencyLabelConfig, SaliencyTrainConfig
from gpr_training.saliency.labels import class_balance, fold_of_sequences, odom_error_labels
from gpr_training.splits import validation_sequences

# --- odometry estimates on pairs the odometry model did not train on -----------------------------------


def odom_validation_mask(n_pairs: int, *, val_fraction: float) -> np.ndarray:
    """(n_pairs,) bool: the pairs of one sequence `gpr_training.odom.train.assemble` holds out for validation."""
    n_val = max(1, int(round(val_fraction * n_pairs)))
    return np.arange(n_pairs) >= n_pairs - n_val


@dataclass(frozen=True, eq=False)
class PairEstimates:
    """The odometry model's unsigned distances on one sequence's N pairs, as recorded and cut again.

    ``factors`` (F,) the speed factors, ``factors[0] == 1`` (the pairs as recorded); ``est_m`` (F, N)
    the estimates and ``true_m`` (F, N) the unsigned true distances [m] of the pairs seen that many
    times faster (`gpr_training.odom.dataset.SequencePairs.recut`); NaN where there is no estimate, no label, or
    the resampled span leaves the pair's segment.
    """

    factors: tuple[float, ...]
    est_m: np.ndarray
    true_m: np.ndarray

    @property
    def complete(self) -> np.ndarray:
        """(N,) bool: the pairs with an estimate and a true distance at every factor."""
        return np.isfinite(self.est_m).all(axis=0) & np.isfinite(self.true_m).all(axis=0)


_CHUNK_PAIRS = 256


def _estimate(
    estimator_factory: Callable[[str], Any],
    sp,
    sel: np.ndarray,
    speed_factors: Sequence[float] = (),
    rng: np.random.Generator | None = None,
) -> PairEstimates:
    from gpr_preproc.config import PreprocConfig

    factors = (1.0, *(float(a) for a in speed_factors))
    est = np.full((len(factors), len(sp)), np.nan)
    true = np.full((len(factors), len(sp)), np.nan)
    true[0] = np.where(sp.labels.valid, np.abs(sp.labels.dist_m), np.nan)
    estimator = estimator_factory(sp.site)
    if sel.any():
        prev = sp.windows[sp.prev_idx[sel]].astype(np.float32)
        curr = sp.windows[sp.curr_idx[sel]].astype(np.float32)
        est[0, sel], _ = estimator.estimate_batch(prev, curr)
    step = PreprocConfig().pair_step_traces
    for row, factor in enumerate(factors[1:], start=1):
        for idx in np.array_split(np.flatnonzero(sel), max(1, -(-int(sel.sum()) // _CHUNK_PAIRS))):
            if idx.size == 0:
                continue
            prev, curr, dist, ok = sp.recut(
                factor, window_traces=sp.windows.shape[-1], step_traces=step, rng=rng, index=idx
            )
            true[row, idx] = np.where(ok, dist, np.nan)
            if ok.any():
                est[row, idx[ok]], _ = estimator.estimate_batch(prev[ok], curr[ok])
    return PairEstimates(factors=factors, est_m=est, true_m=true)


def held_out_estimates(
    pairs: Sequence, odom_weights: Path | str | None = None, *, speed_factors: Sequence[float] = (), seed: int = 0
) -> tuple[list[PairEstimates], dict]:
    """The odometry model's unsigned distances on the pairs it did not train on (NaN elsewhere).

    ``pairs``: `gpr_training.odom.dataset.SequencePairs` of the training sequences. A sequence the model's
    manifest lists among its training data contributes its validation part (the model's own
    split); a sequence it does not list contributes all pairs. Each pair is also cut again at
    ``speed_factors`` (noise top-up seeded by ``seed``). Returns one `PairEstimates` per sequence
    and a description of the source for the manifest.
    """
    from gpr_odom.inference import OdomEstimator
    from gpr_odom.weights import load_weights

    loaded = load_weights(odom_weights)
    manifest = loaded.manifest
    trained_on = set(manifest.get("data", {}).get("sequences") or [])
    val_fraction = manifest.get("train_config", {}).get("val_fraction")
    if trained_on and not isinstance(val_fraction, (int, float)):
        raise LabelError(
            f"{loaded.path}: manifest lacks train_config.val_fraction (needed for its held-out part)"
        )
    estimators: dict[str, OdomEstimator] = {}

    def estimator(site: str) -> OdomEstimator:
        if site not in estimators:
            table = manifest["variance_model"]
            from gpr_odom.velocity import VarianceModel

            variance = VarianceModel.from_list(table.get(site, table[""]))
            estimators[site] = OdomEstimator(
                loaded.model, variance, site=site, model_id=f"odom:{loaded.sha256[:8]}"
            )
        return estimators[site]

    out = []
    for n, sp in enumerate(pairs):
        if sp.name in trained_on:
            sel = odom_validation_mask(len(sp), val_fraction=float(val_fraction)) & sp.labels.valid
        else:
            sel = sp.labels.valid.copy()
        out.append(_estimate(estimator, sp, sel, speed_factors, np.random.default_rng([seed, n])))
    source = {
        "kind": "held_out",
        "speed_factors": [float(a) for a in speed_factors],
        "odom_model": f"odom:{loaded.sha256[:8]}",
        "odom_weights": str(loaded.path.name),
        "odom_val_fraction": val_fraction,
        "note": "the shipped GPR-OdomNet on the pairs its training held out (its validation part)",
    }
    return out, source


def crossfit_estimates(
    pairs: Sequence,
    *,
    folds: int,
    odom_model_cfg=None,
    odom_train_cfg=None,
    speed_factors: Sequence[float] = (),
    progress: bool = True,
) -> tuple[list[PairEstimates], dict]:
    """Out-of-fold odometry distances for every labelled pair, as recorded and cut again at
    ``speed_factors``: K GPR-OdomNets, each trained (by `gpr_training.odom.train.train_odomnet`) on the other
    folds' sequences, predicting its own fold."""
    from gpr_odom.config import ModelConfig
    from gpr_odom.inference import OdomEstimator
    from gpr_preproc.config import PreprocConfig
    from gpr_training.odom.config import TrainConfig
    from gpr_training.odom.train import assemble, train_odomnet

    mcfg = odom_model_cfg if odom_model_cfg is not None else ModelConfig()
    tcfg = odom_train_cfg if odom_train_cfg is not None else TrainConfig()
    pcfg = PreprocConfig()
    fold = fold_of_sequences([sp.name for sp in pairs], [sp.site for sp in pairs], folds=folds)
    out: list[PairEstimates | None] = [None] * len(pairs)
    fold_metrics = []
    for f in range(folds):  # every sequence belongs to one fold, so every entry of out is set
        train = [sp for sp, k in zip(pairs, fold, strict=True) if k != f]
        ts = assemble(
            train,
            sites=mcfg.sites,
            val_fraction=tcfg.val_fraction,
            window_traces=pcfg.window_traces,
            pair_step_traces=pcfg.pair_step_traces,
        )
        if progress:
            print(
                f"cross-fitting fold {f + 1}/{folds}: GPR-OdomNet on {len(train)} sequences, {len(ts)} pairs"
            )
        result = train_odomnet(ts, model_cfg=mcfg, train_cfg=tcfg, progress=progress)
        fold_metrics.append(
            {
                "fold": f,
                "trained_on": [sp.name for sp in train],
                "val_rmse_m": result.metrics["val_rmse_m"],
                "epochs_run": result.metrics["epochs_run"],
            }
        )
        for i, (sp, k) in enumerate(zip(pairs, fold, strict=True)):
            if k == f:
                est = OdomEstimator(result.model, result.variance_model[""], site=sp.site)
                rng = np.random.default_rng([tcfg.seed, i])
                out[i] = _estimate(lambda _site, e=est: e, sp, sp.labels.valid, speed_factors, rng)
    source = {
        "kind": "crossfit",
        "speed_factors": [float(a) for a in speed_factors],
        "folds": folds,
        "odom_train_config": tcfg.to_mapping(),
        "fold_of_sequence": {sp.name: int(k) for sp, k in zip(pairs, fold, strict=True)},
        "fold_metrics": fold_metrics,
    }
    return out, source


# --- the labelled set -------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SaliencySet:
    """Labelled pairs of many sequences. Windows (M, R, W) float16 unit RMS; per pair (N,): window
    indices, label, odometry error [m] (estimate - |truth|), site index, sequence index, validation flag."""

    windows: np.ndarray
    prev_idx: np.ndarray
    curr_idx: np.ndarray
    salient: np.ndarray
    error_m: np.ndarray
    site: np.ndarray
    sequence: np.ndarray
    is_val: np.ndarray
    names: tuple[str, ...]
    sites: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.salient.size)

    def site_names(self, idx: np.ndarray | None = None) -> np.ndarray:
        """Site names (len(idx),) of pairs ``idx`` (default all)."""
        s = self.site if idx is None else self.site[idx]
        return np.array(self.sites, dtype=object)[s]

    def balance(self) -> dict[str, dict[str, Any]]:
        """Class balance of the training and validation pairs, per site and overall."""
        out = {}
        for part, sel in (("train", ~self.is_val), ("val", self.is_val)):
            out[part] = {
                k: {"n_pairs": v.n_pairs, "n_salient": v.n_salient, "salient_fraction": v.salient_fraction}
                for k, v in class_balance(self.salient, self.site_names(), mask=sel).items()
            }
        return out


def build_set(
    pairs: Sequence,
    estimates: Sequence[PairEstimates],
    *,
    label_cfg: SaliencyLabelConfig,
    val_per_site: int = 1,
) -> SaliencySet:
    """Label the pairs (rule ``odom_error`` at the config's speed factors) where every estimate exists
    and split them by sequence."""
    if len(pairs) != len(estimates):
        raise LabelError(f"build_set: {len(pairs)} sequences but {len(estimates)} estimate sets")
    factors = (1.0, *(float(a) for a in label_cfg.speed_factors))
    for sp, e in zip(pairs, estimates, strict=True):
        if tuple(e.factors) != factors:
            raise LabelError(
                f"{sp.name}: estimates at speed factors {list(e.factors)}, the labels need {list(factors)}"
            )
    sites = tuple(sorted({sp.site for sp in pairs}))
    val_names = set(validation_sequences([sp.name for sp in pairs], [sp.site for sp in pairs], val_per_site))
    windows, prev, curr, lab, err, site, seq, val = [], [], [], [], [], [], [], []
    offset = 0
    for n, (sp, e) in enumerate(zip(pairs, estimates, strict=True)):
        use = sp.labels.valid & e.complete
        salient, error = odom_error_labels(
            e.est_m, e.true_m, use, max_error_m=label_cfg.max_error_m, factors=factors
        )
        windows.append(sp.windows)
        prev.append(sp.prev_idx[use] + offset)
        curr.append(sp.curr_idx[use] + offset)
        lab.append(salient[use])
        err.append(error[use])
        site.append(np.full(int(use.sum()), sites.index(sp.site)))
        seq.append(np.full(int(use.sum()), n))
        val.append(np.full(int(use.sum()), sp.name in val_names))
        offset += sp.windows.shape[0]
    out = SaliencySet(
        windows=np.concatenate(windows),
        prev_idx=np.concatenate(prev),
        curr_idx=np.concatenate(curr),
        salient=np.concatenate(lab),
        error_m=np.concatenate(err),
        site=np.concatenate(site).astype(np.int64),
        sequence=np.concatenate(seq).astype(np.int64),
        is_val=np.concatenate(val),
        names=tuple(sp.name for sp in pairs),
        sites=sites,
    )
    for part, sel in (("training", ~out.is_val), ("validation", out.is_val)):
        labels = out.salient[sel]
        if labels.size == 0 or labels.all() or not labels.any():
            raise LabelError(
                f"the {part} pairs need both classes ({int(labels.sum())} salient of {labels.size})"
            )
    return out


# --- training ---------------------------------------------------------------------------------------


@dataclass
class HvsTrainResult:
    """The trained model (best epoch, eval mode), history, metrics and validation scores."""

    model: HvsNet
    history: list[dict[str, float]] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    val_scores: np.ndarray | None = None


def predict_scores(
    model: HvsNet, data: SaliencySet, idx: np.ndarray, *, device: torch.device, batch_size: int = 256
) -> np.ndarray:
    """Scores in [0, 1] (len(idx),) of pairs ``idx`` (eval mode)."""
    model.eval()
    out = []
    with torch.inference_mode():
        for i in range(0, idx.size, batch_size):
            prev, curr = pair_batch(data, idx[i : i + batch_size], device)
            out.append(torch.sigmoid(model(prev, curr)).float().cpu().numpy())
    return np.concatenate(out).astype(np.float64) if out else np.zeros(0)


def weighted_bce(scores: np.ndarray, labels: np.ndarray, *, pos_weight: float) -> float:
    """Mean binary cross-entropy of scores (N,) against labels (N,), positives weighted by ``pos_weight``."""
    p = np.clip(np.asarray(scores, np.float64), 1e-7, 1 - 1e-7)
    y = np.asarray(labels, bool)
    loss = -(pos_weight * y * np.log(p) + (~y) * np.log(1 - p))
    return float(loss.mean()) if loss.size else float("nan")


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (ties count half): P(score of a random positive > a random negative)."""
    s = np.asarray(scores, np.float64)
    y = np.asarray(labels, bool)
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    order = np.argsort(s, kind="mergesort")
    ranks = np.empty(s.size)
    sorted_s = s[order]
    i = 0
    while i < s.size:  # average ranks over ties
        j = i
        while j + 1 < s.size and sorted_s[j + 1] == sorted_s[i]:
            j += 1
        ranks[order[i : j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return float((ranks[y].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def train_hvsnet(
    data: SaliencySet,
    *,
    model_cfg: HvsModelConfig | None = None,
    train_cfg: SaliencyTrainConfig | None = None,
    progress: bool = True,
    log_path: Path | None = None,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
) -> HvsTrainResult:
    """Train a fresh HVS-Net (the variant of ``model_cfg``) on ``data``; epochs go to ``log_path`` (JSON
    lines)."""
    mcfg = model_cfg if model_cfg is not None else HvsModelConfig()
    tcfg = train_cfg if train_cfg is not None else SaliencyTrainConfig()
    device = pick_device(tcfg.device)
    if device.type == "cpu":
        torch.set_num_threads(tcfg.num_threads)
    torch.manual_seed(tcfg.seed)
    rng = np.random.default_rng(tcfg.seed)
    model = HvsNet(mcfg).to(device)
    train_idx = np.flatnonzero(~data.is_val)
    val_idx = np.flatnonzero(data.is_val)
    n_pos = int(data.salient[train_idx].sum())
    pos_weight = (train_idx.size - n_pos) / max(n_pos, 1)
    criterion = torch.nn.BCEWithLogitsLoss(pos_weight=torch.tensor(pos_weight, device=device))
    opt = torch.optim.AdamW(model.parameters(), lr=tcfg.lr, weight_decay=tcfg.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda e: 0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * min(e, tcfg.epochs) / tcfg.epochs))
    )
    labels_t = torch.from_numpy(data.salient.astype(np.float32))
    with EpochRun(model, epochs=tcfg.epochs, patience=tcfg.patience, time_budget_s=tcfg.time_budget_s,
                  log_path=log_path, on_epoch=on_epoch, progress=progress, desc=f"train {mcfg.variant}") as run:
        for epoch in range(tcfg.epochs):
            model.train()
            order = rng.permutation(train_idx)[: tcfg.pairs_per_epoch or None]
            losses = []
            for i in range(0, order.size, tcfg.batch_size):
                b = order[i : i + tcfg.batch_size]
                if b.size < 2:
                    continue
                prev, curr = pair_batch(data, b, device)
                flip = torch.from_numpy(rng.random(b.size) < tcfg.flip_prob).to(device)[:, None, None]
                m_prev, m_curr = mirror_pair(prev, curr)
                prev, curr = torch.where(flip, m_prev, prev), torch.where(flip, m_curr, curr)
                mirror = torch.from_numpy(rng.random(b.size) < tcfg.mirror_prob).to(device)[:, None, None]
                prev, curr = (
                    torch.where(mirror, prev.flip(-1), prev),
                    torch.where(mirror, curr.flip(-1), curr),
                )
                loss = criterion(model(prev, curr), labels_t[b].to(device))
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                losses.append(float(loss.detach()))
                if run.over_budget():
                    break
            sched.step()
            val_scores = predict_scores(model, data, val_idx, device=device)
            row = {
                "epoch": epoch + 1,
                "train_pairs": int(order.size),
                "train_loss": float(np.mean(losses)) if losses else float("nan"),
                "val_loss": weighted_bce(val_scores, data.salient[val_idx], pos_weight=pos_weight),
                "val_auc": roc_auc(val_scores, data.salient[val_idx]),
                "lr": float(opt.param_groups[0]["lr"]),
                "elapsed_s": run.elapsed_s,
            }
            if run.end_epoch(row, row["val_loss"], lambda row=row: {
                "loss": f"{row['train_loss']:.3f}", "val": f"{row['val_loss']:.3f}", "auc": f"{row['val_auc']:.3f}",
                "best": f"{run.best_score:.3f}@{run.best_epoch}"}):
                break
    val_scores = predict_scores(model, data, val_idx, device=device)
    metrics: dict[str, Any] = {
        "val_loss": weighted_bce(val_scores, data.salient[val_idx], pos_weight=pos_weight),
        "val_auc": roc_auc(val_scores, data.salient[val_idx]),
        "pos_weight": pos_weight,
        **run.summary(),
        "device": device.type,
        "n_train_pairs": int(train_idx.size),
        "n_val_pairs": int(val_idx.size),
        "parameters": parameter_count(model),
    }
    model.cpu()
    return HvsTrainResult(model=model, history=run.history, metrics=metrics, val_scores=val_scores)


# --- the decision threshold -------------------------------------------------------------------------


@dataclass(frozen=True)
class ThresholdChoice:
    """The chosen threshold and what it does on the validation pairs (RMSE in m)."""

    threshold: float
    objective: float
    keep_fraction: float
    rmse_all_m: float
    rmse_kept_m: float
    by_site: dict[str, dict[str, float]]

    def as_dict(self) -> dict[str, Any]:
        return {
            "threshold": self.threshold,
            "objective": self.objective,
            "keep_fraction": self.keep_fraction,
            "rmse_all_m": self.rmse_all_m,
            "rmse_kept_m": self.rmse_kept_m,
            "by_site": self.by_site,
        }


def _rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")


def choose_threshold(
    scores: np.ndarray,
    error_m: np.ndarray,
    site: Sequence[str] | np.ndarray,
    *,
    min_keep_fraction: float,
    min_site_keep_fraction: float,
    candidates: int = 201,
) -> ThresholdChoice:
    """The threshold on ``scores`` (N,) that minimises the mean over sites of RMSE(kept)/RMSE(all) of
    the odometry errors ``error_m`` (N,), keeping >= the given fractions overall and of every site.

    Candidates are 0 (keep everything: always allowed, objective 1) and the scores' quantiles;
    a tie goes to the lower threshold (more pairs kept).
    """
    s = np.asarray(scores, np.float64)
    e = np.asarray(error_m, np.float64)
    names = np.asarray(site, dtype=object)
    if not (s.shape == e.shape == names.shape) or s.ndim != 1 or s.size == 0:
        raise LabelError(
            f"choose_threshold: need equal non-empty 1-D arrays, got {s.shape} {e.shape} {names.shape}"
        )
    groups = {g: names == g for g in sorted(set(names.tolist()))}
    rmse_all = {g: _rmse(e[m]) for g, m in groups.items()}
    grid = np.unique(np.concatenate([[0.0], np.quantile(s, np.linspace(0.0, 1.0, candidates))]))
    best = None
    for t in grid:
        kept = s >= t
        if kept.mean() < min_keep_fraction - 1e-12:
            continue
        if any(kept[m].mean() < min_site_keep_fraction - 1e-12 for m in groups.values()):
            continue
        ratios = [_rmse(e[m & kept]) / rmse_all[g] if rmse_all[g] > 0 else 1.0 for g, m in groups.items()]
        objective = float(np.mean(ratios))
        if best is None or objective < best[0] - 1e-12:
            best = (objective, float(t))
    assert best is not None  # t = 0 keeps every pair and is always allowed
    objective, t = best
    kept = s >= t
    by_site = {
        g: {
            "keep_fraction": float(kept[m].mean()),
            "rmse_all_m": rmse_all[g],
            "rmse_kept_m": _rmse(e[m & kept]),
        }
        for g, m in groups.items()
    }
    return ThresholdChoice(
        threshold=t,
        objective=objective,
        keep_fraction=float(kept.mean()),
        rmse_all_m=_rmse(e),
        rmse_kept_m=_rmse(e[kept]),
        by_site=by_site,
    )


