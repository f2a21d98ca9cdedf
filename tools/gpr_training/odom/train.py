"""Training GPR-OdomNet on labelled pairs: RMSE (or Huber, or beta-NLL) loss, seeded, validation split, early stopping.

- Split: whole held-out sequences are the validation pairs (``val_sequences``: by default the
  last `TrainConfig.val_sequences` sequences of each site, `gpr_training.splits.validation_sequences`): a subsurface
  the network never trained on, as at test time. In every other sequence the last
  `val_fraction` of its pairs, and the ``ceil(W / k)`` pairs before them, are left out of
  training (unseen pairs for HVS-Net's held_out labels). Without ``val_sequences`` those tails
  are the validation pairs instead (the old split: the same subsurface, so it is optimistic).
  Validation always uses the fixed pairs, k traces apart, as the node sees them.
- Training pairs: by default (``pairs_per_epoch`` = 0) an epoch is one pass over the fixed pairs,
  as gpr_preproc cuts them; many training subsurfaces keep the speed apart from the kind of ground.
  With ``pairs_per_epoch`` > 0 they are cut afresh every batch from the training sequences'
  trace streams (`sample_pairs`, `gpr_training.odom.dataset.TraceStream.cut`) at any trace offset, not
  only every k traces, and resampled along the track by a speed factor drawn log-uniformly from
  [`speed_factor_min`, `speed_factor_max`] (label exact: the track distance between the
  resampled window stamps). The factor decouples the speed from the subsurface, but the
  interpolation between traces also changes the noise along the track, which the fixed pairs at
  test time do not have. Only the traces before a sequence's held-out tail are cut from.
- Targets: the unsigned label distance (the network cannot see direction).
- Augmentation: superposition (`superpose_prob`): the pair's block of k + W traces plus its own
  mirror image, i.e. ``prev + mirror(curr)`` and ``curr + mirror(prev)``. Echoes add linearly, the
  mirrored block is the same ground passed backwards, and the interval between the two window
  centres maps onto itself, so the label is exact; the window holds twice the echoes per metre at
  the same speed, which stops the network from reading the speed off the echo density of the ground
  it was trained on (docs/DESIGN.md, section 4.5). Time reversal (both windows mirrored along the
  track and swapped: the same ground passed backwards, the same distance: valid because the target is unsigned) with
  probability `flip_prob`; white Gaussian noise of a per-pair sigma up to `noise_std` on both
  windows; the unknown site with probability `site_dropout` (trains the blind scale).
- Loss weights (`speed_balance` > 0, `SpeedWeights`): each training pair's loss times the inverse share of its
  bin of true distance, to the power `speed_balance`: a flatter prior, which the network leans on less.
- Optimiser: AdamW; the learning rate decays along a cosine to 5 % over the run, the run's
  progress being the larger of epochs done / `epochs` and time spent / `time_budget_s` (so it
  has decayed when either limit ends the run). The validated model is an exponential moving
  average of the weights (`ema_decay`; its batch-norm statistics too); the epoch with the best
  validation RMSE (known sites) is kept; stops early after `patience` epochs without progress.
- Afterwards (`calibrate`) each site's scale is set so that the estimates of its validation
  pairs (those whose true distance is at least `calibrate_min_m`, by default every one) add up to
  their true distance (the unknown site's: over every site's, blind), and the variance model is
  fitted on the validation pairs, per site (known site) and for the unknown site. The validation
  figures in the metrics are after this step. Counted in, the standing pairs pull the moving pairs'
  scale low: the network reads a standing pair as its prior, 13-19 cm where the truth is 0.

`gpr-loc train odom` (tools/gpr_loc/commands/train.py) loads the data and writes the weights.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gpr_common.errors import ConfigError
from gpr_common.nn import mirror_pair
from gpr_odom.config import ModelConfig
from gpr_odom.model import GprOdomNet, parameter_count
from gpr_odom.velocity import VarianceModel, fit_variance_model
from gpr_training.epochs import EpochRun
from gpr_training.errors import DatasetError
from gpr_training.odom.config import TrainConfig
from gpr_training.odom.dataset import SequencePairs, TraceStream, normalise_window, white_noise_sigma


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
    streams: tuple[TraceStream | None, ...] = ()
    spans: np.ndarray = field(default_factory=lambda: np.zeros((0, 5), dtype=np.int64))
    """(S, 5) int64 rows ``(sequence, segment, lo, hi, site)``: the trace ranges ``[lo, hi)`` of the
    training sequences' streams that training pairs may be cut from (segments less the held-out tails)."""
    step_traces: int = 8
    """k, the traces between a pair's two windows."""

    def __len__(self) -> int:
        return int(self.target_m.size)


def assemble(
    pairs: Sequence[SequencePairs], *, sites: Sequence[str], val_fraction: float, window_traces: int,
    pair_step_traces: int, val_sequences: Collection[str] | None = None, validation_only: bool = False,
) -> TrainingSet:
    """Concatenate the labelled pairs of several sequences and split them (see the module doc).

    ``val_sequences``: names of the sequences that are validation as a whole; None = the tails.
    ``validation_only``: a set with no training pairs is allowed (to evaluate trained weights on it).
    """
    if not pairs:
        raise DatasetError("no sequences to train on")
    guard = math.ceil(window_traces / pair_step_traces)
    windows, prev, curr, target, site, seq, label, wheel, val = [], [], [], [], [], [], [], [], []
    spans: list[tuple[int, int, int, int, int]] = []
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
        if sp.stream is not None and (val_sequences is None or sp.name not in val_sequences):
            spans += _stream_spans(n, sites.index(sp.site), sp, first_val, window_traces)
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
        streams=tuple(sp.stream for sp in pairs),
        spans=np.array(spans, dtype=np.int64).reshape(-1, 5),
        step_traces=pair_step_traces,
    )
    if not out.is_val.any() or not (validation_only or (~out.is_val).any()):
        raise DatasetError(f"too few labelled pairs to split ({len(out)} in {len(pairs)} sequences)")
    return out


def _stream_spans(
    n: int, site: int, sp: SequencePairs, first_val: int, window_traces: int
) -> list[tuple[int, int, int, int, int]]:
    """Trace ranges of sequence n's stream that end before the first trace of its held-out tail
    (less the Gaussian's reach), one per segment."""
    st = sp.stream
    assert st is not None
    centre = int(np.searchsorted(st.t_ns, sp.t_prev_ns[first_val], side="left"))  # trace W/2 of that window
    cut = centre - window_traces // 2 - st.radius - 1
    out = []
    for g, (lo, hi) in enumerate(st.segments.tolist()):
        hi = min(hi, cut)
        if hi - lo > window_traces:
            out.append((n, g, lo, hi, site))
    return out


def sample_pairs(
    ts: TrainingSet, n: int, rng: np.random.Generator, *, window_traces: int, step_traces: int,
    factor_range: tuple[float, float] = (1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """n labelled training pairs cut from the streams' spans (`TraceStream.cut`): spans drawn by
    length, the speed factor log-uniform in ``factor_range``, the start uniform within the span.

    Returns prev (n, R, W) and curr (n, R, W) float32 unit-RMS windows, the unsigned target (n,)
    float32 [m] and the site index (n,) int64. Pairs the total station does not cover are redrawn.
    The candidates are cut sequence by sequence but kept in the order they were drawn, so a batch
    samples every sequence alike, not the first ones in the set's order.
    """
    if ts.spans.shape[0] == 0:
        raise DatasetError("no trace streams to cut training pairs from (pairs_per_epoch needs them)")
    k, w = step_traces, window_traces
    length = (ts.spans[:, 3] - ts.spans[:, 2]).astype(np.float64)
    lo_f, hi_f = math.log(factor_range[0]), math.log(factor_range[1])
    prev, curr, target, site = [], [], [], []
    got, tries = 0, 0
    while got < n:
        tries += 1
        if tries > 50:
            raise DatasetError(f"could cut only {got} of {n} labelled training pairs from the streams")
        m = (n - got) + (n - got) // 4 + 8
        span = ts.spans[rng.choice(ts.spans.shape[0], size=m, p=length / length.sum())]
        a = np.exp(rng.uniform(lo_f, hi_f, m))
        drawn, parts = [], []
        for seq in np.unique(span[:, 0]):
            sel = np.flatnonzero(span[:, 0] == seq)
            st = ts.streams[int(seq)]
            assert st is not None
            r = st.radius
            first = span[sel, 2] + a[sel] * r
            last = span[sel, 3] - 1 - a[sel] * (k + w - 1 + r)
            ok = last > first
            sel, first, last = sel[ok], first[ok], last[ok]
            if sel.size == 0:
                continue
            start = first + rng.random(sel.size) * (last - first)
            p, c, t0, t1 = st.cut(span[sel, 1], start, a[sel], window_traces=w, step_traces=k, rng=rng)
            dist, valid = st.distance_m(t0, t1)
            drawn.append(sel[valid])
            parts.append((p[valid], c[valid], dist[valid], span[sel[valid], 4]))
        if not drawn:
            continue
        take = np.argsort(np.concatenate(drawn), kind="stable")[: n - got]
        for out, part in zip((prev, curr, target, site), zip(*parts, strict=True), strict=True):
            out.append(np.concatenate(part)[take])
        got += take.size
    return (normalise_window(np.concatenate(prev)), normalise_window(np.concatenate(curr)),
            np.concatenate(target).astype(np.float32), np.concatenate(site).astype(np.int64))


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


def uses_streams(ts: TrainingSet, tcfg: TrainConfig) -> bool:
    """Whether training cuts its pairs from trace streams (``pairs_per_epoch`` > 0 and some to cut from)."""
    return tcfg.pairs_per_epoch > 0 and ts.spans.shape[0] > 0


def _batches(
    ts: TrainingSet, train_idx: np.ndarray, tcfg: TrainConfig, rng: np.random.Generator, window_traces: int
):
    """One epoch of training batches ``(progress within the epoch, prev, curr, target, site)``: numpy
    float32 unit-RMS windows (B, R, W), unsigned targets (B,) [m], site indices (B,). Pairs cut
    afresh from the streams (`sample_pairs`) when ``pairs_per_epoch`` > 0 and the set has streams,
    else the fixed pairs."""
    if uses_streams(ts, tcfg):
        factors = (tcfg.speed_factor_min, tcfg.speed_factor_max)
        for i in range(0, tcfg.pairs_per_epoch, tcfg.batch_size):
            n = min(tcfg.batch_size, tcfg.pairs_per_epoch - i)
            if n < 2:
                continue
            prev, curr, target, site = sample_pairs(ts, n, rng, window_traces=window_traces,
                                                    step_traces=ts.step_traces, factor_range=factors)
            yield i / tcfg.pairs_per_epoch, prev, curr, target, site
        return
    order = rng.permutation(train_idx)
    for i in range(0, order.size, tcfg.batch_size):
        b = order[i : i + tcfg.batch_size]
        if b.size < 2:
            continue
        prev = ts.windows[ts.prev_idx[b]].astype(np.float32)
        curr = ts.windows[ts.curr_idx[b]].astype(np.float32)
        yield i / order.size, prev, curr, ts.target_m[b], ts.site[b]


def superpose_mirror(prev: torch.Tensor, curr: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The pair of (block + its mirror image), block = the k + W traces the pair was cut from.

    prev, curr ``(B, R, W)`` (curr = prev's block shifted by k traces) -> ``prev + mirror(curr)``,
    ``curr + mirror(prev)``, both ``(B, R, W)``: mirroring the block swaps and mirrors the windows,
    and maps the interval between the two window centres onto itself (same label).
    """
    m_prev, m_curr = mirror_pair(prev, curr)
    return prev + m_prev, curr + m_curr


@torch.no_grad()
def _ema_update(avg: torch.nn.Module, live: torch.nn.Module, decay: float) -> None:
    """avg's parameters and float buffers (batch-norm statistics: their own running means over a few
    batches are noisy) move a fraction 1 - decay towards live's; other buffers are copied."""
    for a, p in zip(avg.parameters(), live.parameters(), strict=True):
        a.lerp_(p, 1.0 - decay)
    for a, b in zip(avg.buffers(), live.buffers(), strict=True):
        if a.is_floating_point():
            a.lerp_(b, 1.0 - decay)
        else:
            a.copy_(b)


def calibrate(
    model: GprOdomNet, ts: TrainingSet, val_idx: np.ndarray, *, device: torch.device, scale: bool = True,
    min_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, dict[str, VarianceModel]]:
    """After training: each site's scale set on the validation pairs ``val_idx`` (``scale``; `_calibrate_scale`
    over those whose true distance is at least ``min_m``), then the variance model fitted on them per site and for
    the unknown site (key ""). Returns the validation estimates with the site known and blind (len(val_idx),) each,
    and the variance models."""
    val_pred = predict(model, ts, val_idx, device=device)
    val_blind = predict(model, ts, val_idx, device=device, blind=True)
    if scale:
        val_pred, val_blind = _calibrate_scale(model, ts, val_idx, val_pred, val_blind, min_m=min_m)
    variance = {"": fit_variance_model(val_blind, ts.target_m[val_idx])}
    for s, name in enumerate(ts.sites):
        sel = ts.site[val_idx] == s
        if sel.sum() >= 2:
            variance[name] = fit_variance_model(val_pred[sel], ts.target_m[val_idx][sel])
    return val_pred, val_blind, variance


@torch.no_grad()
def _calibrate_scale(
    model: GprOdomNet, ts: TrainingSet, val_idx: np.ndarray, pred: np.ndarray, blind: np.ndarray, *,
    min_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Each site's learned scale (and the unknown site's) multiplied by sum(true) / sum(estimated)
    over its validation pairs whose true distance is at least ``min_m``; returns the validation
    estimates (len(val_idx),) rescaled."""
    true = ts.target_m[val_idx].astype(np.float64)
    moving = true >= min_m
    pred, blind = pred.copy(), blind.copy()
    for s in range(len(ts.sites)):
        sel = (ts.site[val_idx] == s) & moving
        if sel.sum() >= 2 and pred[sel].sum() > 0:
            factor = float(true[sel].sum() / pred[sel].astype(np.float64).sum())
            model.site_log_scale[s] += math.log(factor)
            pred[ts.site[val_idx] == s] *= factor
    if blind[moving].sum() > 0:
        factor = float(true[moving].sum() / blind[moving].astype(np.float64).sum())
        model.site_log_scale[model.unknown_site] += math.log(factor)
        blind *= factor
    return pred, blind


ROW_NOISE_FLOOR = 0.2
"""Rows quieter than this fraction of the median row (the first rows, before the airwave) are weighted as
if this noisy: no row gets more than 5 times the weight of a typical one."""


def row_noise(traces: np.ndarray) -> np.ndarray:
    """Robust white-noise level (R,) per row of a trace stream (T, R), from second differences along the track."""
    x = traces.astype(np.float32)
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    return white_noise_sigma(d2, axis=0)


def row_weights(ts: TrainingSet, train_idx: np.ndarray, rows: int) -> np.ndarray:
    """(sites + 1, R) float32 row weights: per site 1 / the median over its training sequences of their noise
    profiles (`row_noise`, each scaled to median 1), floored at `ROW_NOISE_FLOOR`; the last row (unknown site)
    from every sequence; each row of the result scaled to mean 1. A site without training sequences gets 1."""
    seqs = np.unique(ts.sequence[train_idx])
    profiles, owner = [], []
    for q in seqs:
        stream = ts.streams[q] if q < len(ts.streams) else None
        if stream is not None:
            prof = row_noise(stream.traces)
        else:
            w = ts.windows[np.unique(ts.curr_idx[train_idx][ts.sequence[train_idx] == q])].astype(np.float32)
            prof = row_noise(np.concatenate(list(w.transpose(0, 2, 1)), axis=0))
        prof = prof / max(float(np.median(prof)), 1e-12)
        profiles.append(prof)
        owner.append(int(ts.site[train_idx][ts.sequence[train_idx] == q][0]))
    profiles, owner = np.array(profiles), np.array(owner)
    out = np.ones((len(ts.sites) + 1, rows), dtype=np.float64)
    for s in range(len(ts.sites) + 1):
        sel = profiles[owner == s] if s < len(ts.sites) else profiles
        if len(sel):
            out[s] = 1.0 / np.maximum(np.median(sel, axis=0), ROW_NOISE_FLOOR)
    return (out / out.mean(axis=1, keepdims=True)).astype(np.float32)


def _mean(x: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
    return torch.mean(x) if weight is None else torch.mean(weight * x)


def beta_nll(err_m: torch.Tensor, log_var: torch.Tensor, scale_m: torch.Tensor, beta: float,
             weight: torch.Tensor | None = None) -> torch.Tensor:
    """The beta-weighted Gaussian negative log-likelihood (Seitzer et al., 2022) of errors ``err_m`` (B,) [m]
    under variances ``exp(log_var)`` (B,) [m^2], in units of ``scale_m`` (the label spread): each pair's
    NLL times its variance (not differentiated) to the power ``beta``, averaged (each pair times ``weight``
    (B,) when given)."""
    lv = log_var - 2.0 * torch.log(scale_m)
    nll = 0.5 * (lv + (err_m / scale_m) ** 2 * torch.exp(-lv))
    return _mean(nll * torch.exp(beta * lv).detach() if beta > 0 else nll, weight)


def huber(err_m: torch.Tensor, delta_m: float, weight: torch.Tensor | None = None) -> torch.Tensor:
    """The mean Huber loss of errors ``err_m`` (B,) [m] over ``delta_m``: err^2 / (2 delta) within ±delta,
    |err| - delta / 2 beyond, so every error beyond delta pulls with the same unit gradient (the median's).
    Each pair times ``weight`` (B,) when given."""
    each = torch.nn.functional.huber_loss(err_m, torch.zeros_like(err_m), delta=delta_m, reduction="none")
    return _mean(each, weight) / delta_m


def weighted_rmse(err_m: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """The root of the mean squared error ``err_m`` (B,) [m], each pair's square times ``weight`` (B,) when given."""
    return torch.sqrt(_mean(err_m**2, weight) + 1e-12)


@dataclass(frozen=True)
class SpeedWeights:
    """Loss weights that flatten the distribution of true distances the network trains on.

    A network trained on the squared error learns the mean distance given the pair, so where a pair reads
    only roughly it is drawn towards the common distances: its slope of estimate on truth falls below 1 by
    about prior variance / (prior variance + reading variance). Weighting each pair by how rare its distance is
    makes the effective prior flatter. ``edges_m`` (K + 1,) bin edges [m] of ``bin_m``, ``share`` (K,) the
    fraction of the pairs in each bin, ``weight`` (K,) the weight of a distance in each bin: share^-alpha, at
    most ``max_weight`` times the smallest, mean 1 over the training pairs it was fitted on (an empty bin, or a
    distance beyond the last, gets the cap).
    """

    edges_m: np.ndarray
    share: np.ndarray
    weight: np.ndarray

    @classmethod
    def fit(cls, target_m: np.ndarray, *, alpha: float, bin_m: float, max_weight: float) -> SpeedWeights:
        t = np.abs(np.asarray(target_m, np.float64))
        edges = np.arange(0.0, float(t.max()) + 2 * bin_m, bin_m)
        counts = np.histogram(t, bins=edges)[0].astype(np.float64)
        held = counts > 0
        w = np.full(counts.shape, np.inf)  # empty bins: the cap, below
        w[held] = counts[held] ** -alpha
        w = np.minimum(w, max_weight * w[held].min())
        w /= np.sum(w * counts) / counts.sum()
        return cls(edges_m=edges, share=counts / counts.sum(), weight=w)

    def __call__(self, target_m: np.ndarray) -> np.ndarray:
        """(B,) float32 weights of distances ``target_m`` (B,) [m]."""
        k = np.clip(np.searchsorted(self.edges_m, np.abs(target_m), side="right") - 1, 0, self.weight.size - 1)
        return self.weight[k].astype(np.float32)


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
    if (tcfg.loss == "beta_nll") != mcfg.variance_head:
        raise ConfigError(f"gpr_odom_train.loss {tcfg.loss!r} needs gpr_odom_model.variance_head "
                          f"{tcfg.loss == 'beta_nll'}, got {mcfg.variance_head}")
    device = pick_device(tcfg.device)
    if device.type == "cpu":
        torch.set_num_threads(tcfg.num_threads)
    torch.manual_seed(tcfg.seed)
    rng = np.random.default_rng(tcfg.seed)
    model = GprOdomNet(mcfg)
    train_idx = np.flatnonzero(~ts.is_val)
    val_idx = np.flatnonzero(ts.is_val)
    model.set_label_stats(float(ts.target_m[train_idx].mean()), float(ts.target_m[train_idx].std()))
    weigh = (SpeedWeights.fit(ts.target_m[train_idx], alpha=tcfg.speed_balance, bin_m=tcfg.speed_balance_bin_m,
                              max_weight=tcfg.speed_balance_max_weight) if tcfg.speed_balance > 0 else None)
    if mcfg.whiten_rows:
        model.row_weight.copy_(torch.from_numpy(row_weights(ts, train_idx, mcfg.rows)))
    model.to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=tcfg.lr, weight_decay=tcfg.weight_decay)
    kept = copy.deepcopy(model) if tcfg.ema_decay > 0 else model  # the model validated and kept
    with EpochRun(kept, epochs=tcfg.epochs, patience=tcfg.patience, time_budget_s=tcfg.time_budget_s,
                  log_path=log_path, on_epoch=on_epoch, progress=progress, desc="train odom") as run:
        for epoch in range(tcfg.epochs):
            model.train()
            losses = []
            for b0, prev, curr, target, site in _batches(ts, train_idx, tcfg, rng, mcfg.window_traces):
                done = max((epoch + b0) / tcfg.epochs, run.elapsed_s / tcfg.time_budget_s)
                for group in opt.param_groups:
                    group["lr"] = tcfg.lr * _cosine(done)
                prev, curr = torch.from_numpy(prev).to(device), torch.from_numpy(curr).to(device)
                n = prev.shape[0]
                if tcfg.superpose_prob > 0:
                    sup = torch.from_numpy(rng.random(n) < tcfg.superpose_prob).to(device)[:, None, None]
                    both = superpose_mirror(prev, curr)
                    prev, curr = torch.where(sup, both[0], prev), torch.where(sup, both[1], curr)
                flip = torch.from_numpy(rng.random(n) < tcfg.flip_prob).to(device)[:, None, None]
                m_prev, m_curr = mirror_pair(prev, curr)
                prev, curr = torch.where(flip, m_prev, prev), torch.where(flip, m_curr, curr)
                if tcfg.noise_std > 0:
                    sigma = torch.from_numpy(rng.random(n, dtype=np.float32) * tcfg.noise_std).to(device)
                    sigma = sigma[:, None, None]
                    prev = prev + sigma * torch.randn_like(prev)
                    curr = curr + sigma * torch.randn_like(curr)
                site = np.where(rng.random(n) < tcfg.site_dropout, model.unknown_site, site)
                pred, log_var = model.forward_with_log_var(prev, curr, torch.from_numpy(site).to(device))
                err = pred - torch.from_numpy(target).to(device)
                rmse_t = weighted_rmse(err.detach())
                w = None if weigh is None else torch.from_numpy(weigh(target)).to(device)
                if log_var is not None:
                    loss = beta_nll(err, log_var, model.label_std_m, tcfg.nll_beta, w)
                elif tcfg.loss == "huber":
                    loss = huber(err, tcfg.huber_delta_m, w)
                else:
                    loss = weighted_rmse(err, w)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                if kept is not model:
                    _ema_update(kept, model, tcfg.ema_decay)
                losses.append(float(rmse_t))
                if run.over_budget():
                    break
            val_rmse = rmse(predict(kept, ts, val_idx, device=device), ts.target_m[val_idx])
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
    model = kept
    val_pred, val_blind, variance = calibrate(model, ts, val_idx, device=device, scale=tcfg.calibrate_scale,
                                              min_m=tcfg.calibrate_min_m)
    metrics = _metrics(ts, val_idx, val_pred, val_blind)
    metrics.update(
        **run.summary(), device=device.type, val_rmse_before_calibration_m=run.best_score,
        training_pairs="streams" if uses_streams(ts, tcfg) else "fixed",
        n_train_pairs=int(train_idx.size), n_val_pairs=int(val_idx.size), parameters=parameter_count(model),
    )
    model.cpu()
    return TrainResult(model=model, variance_model=variance, history=run.history, metrics=metrics,
                       val_pred_m=val_pred)


def _metrics(ts: TrainingSet, val_idx: np.ndarray, pred: np.ndarray, blind: np.ndarray) -> dict[str, Any]:
    from gpr_odom.velocity import direction_from_displacement
    from gpr_training.odom.metrics import displacement_metrics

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


