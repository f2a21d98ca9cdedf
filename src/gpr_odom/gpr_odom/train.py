"""Training GPR-OdomNet on labelled pairs: RMSE loss, seeded, validation split, early stopping.

- Split: whole held-out sequences are the validation pairs (``val_sequences``: by default the
  last `TrainConfig.val_sequences` sequences of each site, `validation_sequences`): a subsurface
  the network never trained on, as at test time. In every other sequence the last
  `val_fraction` of its pairs, and the ``ceil(W / k)`` pairs before them, are left out of
  training (unseen pairs for HVS-Net's held_out labels). Without ``val_sequences`` those tails
  are the validation pairs instead (the old split: the same subsurface, so it is optimistic).
- Targets: the unsigned label distance (the network cannot see direction).
- Augmentation: time reversal (both windows mirrored along the track and swapped: the same
  ground passed backwards, the same distance: valid because the target is unsigned) with
  probability `flip_prob`; white Gaussian noise of a per-pair sigma up to `noise_std` on both
  windows; the unknown site with probability `site_dropout` (trains the blind scale).
- Optimiser: AdamW; the learning rate decays along a cosine to 5 % over the run, the run's
  progress being the larger of epochs done / `epochs` and time spent / `time_budget_s` (so it
  has decayed when either limit ends the run); the epoch with the best validation RMSE (known
  sites) is kept; stops early after `patience` epochs without progress.
- Afterwards the variance model is fitted on the validation pairs, per site (known site) and
  for the unknown site.

`gpr-loc train odom` (tools/gpr_loc/commands/train.py) loads the data and writes the weights.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gpr_odom.config import ModelConfig, TrainConfig
from gpr_odom.dataset import SequencePairs
from gpr_odom.epochs import EpochRun
from gpr_odom.errors import DatasetError
from gpr_odom.model import GprOdomNet, parameter_count
from gpr_odom.velocity import VarianceModel, fit_variance_model


@dataclass(frozen=True, eq=False)
class TrainingSet:
    """Labelled pairs of many sequences, split. Per pair (N,): window indices, unsigned target,
    site index, sequence number, signed label, wheel displacement, validation flag."""

    windows: np.ndarray  # (M, R, W) float16
    prev_idx: np.ndarray
    curr_idx: np.ndarray
    target_m: np.ndarray
    site: np.ndarray
    sequence: np.ndarray
    label_m: np.ndarray
    wheel_m: np.ndarray
    is_val: np.ndarray
    names: tuple[str, ...]
    sites: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.target_m.size)


def validation_sequences(names: Sequence[str], sites: Sequence[str], per_site: int) -> list[str]:
    """The sequences held out whole for validation: per site the last ``per_site`` of ``names``
    (in their order), but never all of a site's (at most all but one). ``sites[i]`` is the site of
    ``names[i]``."""
    out: list[str] = []
    if per_site <= 0:
        return out
    for site in dict.fromkeys(sites):
        mine = [n for n, s in zip(names, sites, strict=True) if s == site]
        out += mine[len(mine) - min(per_site, len(mine) - 1):] if len(mine) > 1 else []
    return out


def assemble(
    pairs: Sequence[SequencePairs], *, sites: Sequence[str], val_fraction: float, window_traces: int,
    pair_step_traces: int, val_sequences: Collection[str] | None = None,
) -> TrainingSet:
    """Concatenate the labelled pairs of several sequences and split them (see the module doc).

    ``val_sequences``: names of the sequences that are validation as a whole; None = the tails.
    """
    if not pairs:
        raise DatasetError("no sequences to train on")
    guard = math.ceil(window_traces / pair_step_traces)
    windows, prev, curr, target, site, seq, label, wheel, val = [], [], [], [], [], [], [], [], []
    offset = 0
    for n, sp in enumerate(pairs):
        if sp.site not in sites:
            known = ", ".join(sites)
            raise DatasetError(f"{sp.name}: site {sp.site!r} is not one of the model's sites {known}")
        count = len(sp)
        n_val = max(1, int(round(val_fraction * count)))
        first_val = count - n_val
        position = np.arange(count)
        in_tail = position >= first_val
        if val_sequences is None:
            is_val = in_tail
            keep = sp.labels.valid & (is_val | (position < first_val - guard))
        elif sp.name in val_sequences:
            is_val = np.ones(count, dtype=bool)
            keep = sp.labels.valid.copy()
        else:
            is_val = np.zeros(count, dtype=bool)
            keep = sp.labels.valid & (position < first_val - guard)
        windows.append(sp.windows)
        prev.append(sp.prev_idx[keep] + offset)
        curr.append(sp.curr_idx[keep] + offset)
        label.append(sp.labels.dist_m[keep])
        wheel.append(sp.labels.wheel_m[keep])
        target.append(np.abs(sp.labels.dist_m[keep]))
        site.append(np.full(int(keep.sum()), sites.index(sp.site)))
        seq.append(np.full(int(keep.sum()), n))
        val.append(is_val[keep])
        offset += sp.windows.shape[0]
    out = TrainingSet(
        windows=np.concatenate(windows),
        prev_idx=np.concatenate(prev),
        curr_idx=np.concatenate(curr),
        target_m=np.concatenate(target).astype(np.float32),
        site=np.concatenate(site).astype(np.int64),
        sequence=np.concatenate(seq).astype(np.int64),
        label_m=np.concatenate(label),
        wheel_m=np.concatenate(wheel),
        is_val=np.concatenate(val),
        names=tuple(sp.name for sp in pairs),
        sites=tuple(sites),
    )
    if not (~out.is_val).any() or not out.is_val.any():
        raise DatasetError(f"too few labelled pairs to split ({len(out)} in {len(pairs)} sequences)")
    return out


@dataclass
class TrainResult:
    """The trained model (best epoch, eval mode), its variance models, history and metrics."""

    model: GprOdomNet
    variance_model: dict[str, VarianceModel]
    history: list[dict[str, float]] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    val_pred_m: np.ndarray | None = None


def pick_device(name: str) -> torch.device:
    """cuda when asked for and present (auto: when present), else cpu."""
    if name in ("auto", "cuda") and torch.cuda.is_available():
        return torch.device("cuda")
    return torch.device("cpu")


def pair_batch(ts: Any, idx: np.ndarray, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """Both windows (len(idx), R, W) of pairs ``idx`` of a set with ``windows``, ``prev_idx``, ``curr_idx``."""
    prev = torch.from_numpy(ts.windows[ts.prev_idx[idx]].astype(np.float32)).to(device)
    curr = torch.from_numpy(ts.windows[ts.curr_idx[idx]].astype(np.float32)).to(device)
    return prev, curr


def predict(model: GprOdomNet, ts: TrainingSet, idx: np.ndarray, *, device: torch.device, blind: bool = False,
            batch_size: int = 256) -> np.ndarray:
    """The model's distances (len(idx),) for pairs ``idx`` of a training set (eval mode)."""
    model.eval()
    out = []
    with torch.inference_mode():
        for i in range(0, idx.size, batch_size):
            b = idx[i : i + batch_size]
            prev, curr = pair_batch(ts, b, device)
            site = torch.from_numpy(np.full(b.size, model.unknown_site) if blind else ts.site[b]).to(device)
            out.append(model(prev, curr, site).float().cpu().numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def _cosine(done: float) -> float:
    """Learning-rate factor at training progress ``done`` in [0, 1]: cosine from 1 down to 0.05."""
    return 0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * min(max(done, 0.0), 1.0)))


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2)))


def train_odomnet(
    ts: TrainingSet,
    *,
    model_cfg: ModelConfig | None = None,
    train_cfg: TrainConfig | None = None,
    progress: bool = True,
    log_path: Path | None = None,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
) -> TrainResult:
    """Train a fresh GPR-OdomNet on ``ts``; every epoch's figures go to ``log_path`` (JSON lines)."""
    mcfg = model_cfg if model_cfg is not None else ModelConfig()
    tcfg = train_cfg if train_cfg is not None else TrainConfig()
    device = pick_device(tcfg.device)
    if device.type == "cpu":
        torch.set_num_threads(tcfg.num_threads)
    torch.manual_seed(tcfg.seed)
    rng = np.random.default_rng(tcfg.seed)
    model = GprOdomNet(mcfg)
    train_idx = np.flatnonzero(~ts.is_val)
    val_idx = np.flatnonzero(ts.is_val)
    model.set_label_stats(float(ts.target_m[train_idx].mean()), float(ts.target_m[train_idx].std()))
    model.to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=tcfg.lr, weight_decay=tcfg.weight_decay)
    with EpochRun(model, epochs=tcfg.epochs, patience=tcfg.patience, time_budget_s=tcfg.time_budget_s,
                  log_path=log_path, on_epoch=on_epoch, progress=progress, desc="train odom") as run:
        for epoch in range(tcfg.epochs):
            model.train()
            order = rng.permutation(train_idx)
            losses = []
            for i in range(0, order.size, tcfg.batch_size):
                b = order[i : i + tcfg.batch_size]
                if b.size < 2:
                    continue
                done = max((epoch + i / order.size) / tcfg.epochs, run.elapsed_s / tcfg.time_budget_s)
                for group in opt.param_groups:
                    group["lr"] = tcfg.lr * _cosine(done)
                prev, curr = pair_batch(ts, b, device)
                flip = torch.from_numpy(rng.random(b.size) < tcfg.flip_prob).to(device)[:, None, None]
                prev, curr = (torch.where(flip, curr.flip(-1), prev), torch.where(flip, prev.flip(-1), curr))
                if tcfg.noise_std > 0:
                    sigma = torch.from_numpy(rng.random(b.size, dtype=np.float32) * tcfg.noise_std).to(device)
                    sigma = sigma[:, None, None]
                    prev = prev + sigma * torch.randn_like(prev)
                    curr = curr + sigma * torch.randn_like(curr)
                site = np.where(rng.random(b.size) < tcfg.site_dropout, model.unknown_site, ts.site[b])
                target = torch.from_numpy(ts.target_m[b]).to(device)
                pred = model(prev, curr, torch.from_numpy(site).to(device))
                loss = torch.sqrt(torch.mean((pred - target) ** 2) + 1e-12)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                losses.append(float(loss.detach()))
                if run.over_budget():
                    break
            val_rmse = rmse(predict(model, ts, val_idx, device=device), ts.target_m[val_idx])
            row = {
                "epoch": epoch + 1,
                "train_rmse_m": float(np.mean(losses)) if losses else float("nan"),
                "val_rmse_m": val_rmse,
                "lr": float(opt.param_groups[0]["lr"]),
                "elapsed_s": run.elapsed_s,
            }
            if run.end_epoch(row, val_rmse, lambda row=row: {
                "train": f"{row['train_rmse_m'] * 100:.2f}cm", "val": f"{row['val_rmse_m'] * 100:.2f}cm",
                "best": f"{run.best_score * 100:.2f}cm@{run.best_epoch}"}):
                break
    val_pred = predict(model, ts, val_idx, device=device)
    val_blind = predict(model, ts, val_idx, device=device, blind=True)
    variance = {"": fit_variance_model(val_blind, ts.target_m[val_idx])}
    for s, name in enumerate(ts.sites):
        sel = ts.site[val_idx] == s
        if sel.sum() >= 2:
            variance[name] = fit_variance_model(val_pred[sel], ts.target_m[val_idx][sel])
    metrics = _metrics(ts, val_idx, val_pred, val_blind)
    metrics.update(
        **run.summary(), device=device.type,
        n_train_pairs=int(train_idx.size), n_val_pairs=int(val_idx.size), parameters=parameter_count(model),
    )
    model.cpu()
    return TrainResult(model=model, variance_model=variance, history=run.history, metrics=metrics,
                       val_pred_m=val_pred)


def _metrics(ts: TrainingSet, val_idx: np.ndarray, pred: np.ndarray, blind: np.ndarray) -> dict[str, Any]:
    from gpr_odom.metrics import displacement_metrics
    from gpr_odom.velocity import direction_from_displacement

    true = ts.label_m[val_idx]
    names = np.array(ts.names, dtype=object)[ts.sequence[val_idx]]
    signed = direction_from_displacement(ts.wheel_m[val_idx]) * pred
    out: dict[str, Any] = {"val_rmse_m": rmse(pred, ts.target_m[val_idx]),
                           "val_rmse_blind_m": rmse(blind, ts.target_m[val_idx])}
    for s, site in enumerate(ts.sites):
        sel = ts.site[val_idx] == s
        if not sel.any():
            continue
        gpr = displacement_metrics(signed, true, names, mask=sel)
        wheel = displacement_metrics(ts.wheel_m[val_idx], true, names, mask=sel)
        out[f"val_{site}"] = {"gpr": gpr.as_row(), "wheel": wheel.as_row()}
    return out


