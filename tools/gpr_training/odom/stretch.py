"""The reading stretch of trained GPR-OdomNet weights (the manifest's ``reading_stretch``).

A network trained on the squared error reads the mean distance given the pair: where a pair reads only to
within a few cm, the estimate is drawn towards the common training distances, and its slope on the truth is
below 1 (about sigma_p^2 / (sigma_p^2 + sigma^2), sigma_p the spread of the training distances). A factor
graph wants an error that does not depend on the truth. After the HVS gate is trained on the network's
errors, each site's estimates are stretched back to slope 1 (`gpr_odom.velocity.ReadingStretch`): the slope
is the least-squares one of estimate on truth over the moving pairs the gate keeps of the held-out training
sequences (the manifest's ``data.validation_sequences``, whole sequences the network never saw), the pivot
their mean estimate, so the site's scale, set on all those pairs in training, is kept. The site's variance
model is then fitted to the stretched estimates of all its held-out pairs, as training fits it. More labelled
sequences the network never trained on may join the held-out ones (`gpr-loc train stretch --extra-sequences`).
How well a site's slope is known is the spread between subsurfaces: `slope_interval` bootstraps it over the
sequences.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gpr_odom.errors import OdomInputError
from gpr_odom.velocity import ReadingStretch, VarianceModel, fit_reading_stretch, fit_variance_model
from gpr_training.odom.train import TrainingSet

MOVING_M = 0.05
"""The stretch is fitted on pairs whose true distance is at least this [m] (the reading diagnostics' moving)."""
MIN_PAIRS = 100
"""A site with fewer gate-kept moving pairs than this keeps its estimates as they are."""
BOOTSTRAP_DRAWS = 2000
"""Resamples of a site's sequences behind `slope_interval`."""


@dataclass(frozen=True)
class SiteStretch:
    """One site's outcome: the stretch (None: too few pairs, or estimates that do not rise with the truth), the
    variance model of its estimates as they will be read (stretched or not; None for a site with fewer than two
    held-out pairs), the pairs the stretch was fitted on and why there is none; with the pairs' sequences given,
    how many sequences they come from and the 90 % bootstrap interval of the slope over them."""

    site: str
    stretch: ReadingStretch | None
    variance: VarianceModel | None
    n_fit: int
    reason: str = ""
    n_sequences: int = 0
    slope_interval: tuple[float, float] | None = None


def fit_site_stretches(
    est_m: np.ndarray, true_m: np.ndarray, site: np.ndarray, sites: tuple[str, ...] | list[str], kept: np.ndarray,
    *, min_m: float = MOVING_M, min_pairs: int = MIN_PAIRS, sequence: np.ndarray | None = None,
) -> list[SiteStretch]:
    """Per site of ``sites``: the stretch of held-out pairs' estimates ``est_m`` (N,) [m] (clipped at 0 first, as
    the estimator does) against their true distances ``true_m`` (N,) [m], ``site`` (N,) int the index into
    ``sites``, ``kept`` (N,) bool the gate's decisions; ``sequence`` (N,) int, each pair's sequence, adds the
    slope's `slope_interval`. A site left unstretched gets the variance model training fits (on its unclipped
    estimates), so that a second run, or one with fewer sites stretched, undoes the first."""
    raw = np.asarray(est_m, dtype=np.float64)
    est = np.maximum(raw, 0.0)
    true = np.abs(np.asarray(true_m, dtype=np.float64))
    out = []
    for s, name in enumerate(sites):
        sel = np.asarray(site) == s
        fit = sel & np.asarray(kept, dtype=bool) & (true >= min_m)
        n = int(fit.sum())
        stretch, reason = None, f"{n} kept moving pairs, fewer than {min_pairs}"
        if n >= min_pairs:
            try:
                stretch, reason = fit_reading_stretch(est[fit], true[fit]), ""
            except OdomInputError as exc:
                reason = str(exc)
        variance = None
        if stretch is not None:
            variance = fit_variance_model(stretch.apply(est[sel]), true[sel])
        elif sel.sum() >= 2:
            variance = fit_variance_model(raw[sel], true[sel])
        n_seq, interval = 0, None
        if stretch is not None and sequence is not None:
            seq = np.asarray(sequence)[fit]
            n_seq, interval = np.unique(seq).size, slope_interval(est[fit], true[fit], seq)
        out.append(SiteStretch(name, stretch, variance, n, reason, n_seq, interval))
    return out


def slope_interval(
    est_m: np.ndarray, true_m: np.ndarray, sequence: np.ndarray, *, level: float = 0.9,
    draws: int = BOOTSTRAP_DRAWS, seed: int = 0,
) -> tuple[float, float]:
    """The ``level`` interval of the least-squares slope of ``est_m`` (N,) on ``true_m`` (N,) when the
    sequences ``sequence`` (N,) are drawn again with replacement (a pair's error belongs to its subsurface, so
    the sequences, not the pairs, are the independent draws). Resamples whose truth does not vary are left out."""
    _, inv = np.unique(np.asarray(sequence), return_inverse=True)
    e, t = np.asarray(est_m, dtype=np.float64), np.asarray(true_m, dtype=np.float64)
    t = t - t.mean()  # the slope does not change; the sums below lose less precision
    sums = np.stack([np.bincount(inv, weights=w) for w in (np.ones_like(e), e, t, e * t, t * t)])  # (5, S)
    n_seq = sums.shape[1]
    counts = np.random.default_rng(seed).multinomial(n_seq, np.full(n_seq, 1.0 / n_seq), size=draws)  # (draws, S)
    n, se, st, set_, stt = (counts @ sums.T).T  # each (draws,): the sums over the drawn sequences
    var = stt - st * st / n
    ok = var > 1e-12 * np.maximum(stt, 1e-30)
    slopes = (set_[ok] - se[ok] * st[ok] / n[ok]) / var[ok]
    lo, hi = np.quantile(slopes, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def held_out_set(
    manifest: dict[str, Any], sites: Sequence[str], folders: Sequence[Path], *,
    preproc_overrides: dict | None = None, workers: int = 1,
) -> TrainingSet:
    """The labelled pairs of sequences the weights never trained on, ``folders`` (their manifest's
    ``data.validation_sequences``, found by the caller, and any more), cut and labelled as the manifest says the
    held-out ones were in training: a validation-only `TrainingSet` over the model's ``sites``."""
    from gpr_training.odom.config import LabelConfig
    from gpr_training.odom.dataset import load_pairs
    from gpr_training.odom.train import assemble

    pairs = load_pairs(list(folders), labels=LabelConfig(**manifest.get("label_config", {})), progress=False,
                       preproc_overrides=preproc_overrides, workers=workers)
    pre = manifest["preproc_config"]
    return assemble(pairs, sites=sites, val_fraction=float(manifest.get("train_config", {}).get("val_fraction", 0.1)),
                    window_traces=int(pre["window_traces"]), pair_step_traces=int(pre["pair_step_traces"]),
                    val_sequences=[f.name for f in folders], validation_only=True)


def gate_kept(ts: TrainingSet, gate) -> np.ndarray:  # noqa: ANN001 (a gpr_saliency.inference.SaliencyGate)
    """(len(ts),) bool: the pairs of ``ts`` that ``gate`` keeps."""
    return gate.decide_batch(ts.windows[ts.prev_idx].astype(np.float32), ts.windows[ts.curr_idx].astype(np.float32))[1]
