"""Labels of B-scan pairs for HVS-Net, computed instead of drawn by hand.

Rule ``odom_error`` (the default; the shipped weights are trained on it): a pair is salient
when GPR-OdomNet's estimate of the distance between the window stamps is within
``max_error_m`` of the total-station distance::

    salient = | d_est - |d_true| | < max_error_m

Both distances are unsigned: the network cannot see the direction (it comes from the wheel
encoder), so a wrong sign is not the pair's fault. ``d_true`` is `gpr_training.odom.dataset`'s label.

A model that outputs its prior, the mean distance, passes that test on every pair whose distance
happens to lie near the mean, whatever the pair shows. With speed factors ``a`` (``speed_factors``),
the pair must also be read when cut again from the trace stream with its traces resampled by each
``a`` (`gpr_training.odom.dataset.SequencePairs.recut`: the same ground seen ``a`` times faster, true
distance about ``a d_true``), within ``a max_error_m``::

    salient = all over a in (1, *speed_factors): | d_est(a) - d_true(a) | < a max_error_m

Only a pair whose picture carries the speed passes at every factor.

``d_est`` must come from a model that did not train on the pair, or the error says how well
the model remembers, not how well the pair can be read. Two ways (`gpr_training.saliency.train`):

- held-out part: the shipped odometry model on its own validation pairs (the last part of
  every training sequence, which its training left out); cheap, the default of `make train`;
- cross-fitting: K odometry models, each trained on the sequences of K-1 folds and predicting
  the fold it left out (`fold_of_sequences`: by seed rank within each site, so every fold
  holds every site); every labelled pair is used, at K extra odometry trainings.

Rule ``reflector_energy`` (comparison only, synthetic sequences only, never used by a node):
the generator's truth sidecar gives, per trace, the noise-free echo energy of the point,
line and rebar reflectors under the antenna. A pair's SNR is the mean of that energy over
the traces both windows cover, divided by the white-noise energy of one trace (noise sigma^2
x samples per trace); salient when ``SNR > min_reflector_snr``. Planar interfaces are not
counted: a flat layer looks the same at every position and shows no motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gpr_training.errors import LabelError, TrainingInputError


def _vector(name: str, x: np.ndarray, n: int | None = None, *, kind: str = "f") -> np.ndarray:
    a = np.asarray(x)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        raise TrainingInputError(f"{name}: expected shape ({n if n is not None else 'N'},), got {a.shape}")
    if kind == "f" and a.dtype.kind not in "iuf":
        raise TrainingInputError(f"{name}: expected numbers, got dtype {a.dtype}")
    return a


def odom_error_labels(
    est_m: np.ndarray,
    true_m: np.ndarray,
    valid: np.ndarray | None = None,
    *,
    max_error_m: float,
    factors: Sequence[float] = (1.0,),
) -> tuple[np.ndarray, np.ndarray]:
    """The ``odom_error`` rule for N pairs, each as recorded and cut again at F - 1 speed factors.

    est_m (N,) or (F, N) the odometry model's unsigned distance [m]; true_m of the same shape, the
    signed (or unsigned) true distance [m]; row f is the pair seen ``factors[f]`` times faster, its
    tolerance ``factors[f] * max_error_m`` (row 0 the pair as recorded, factor 1); valid (N,) bool
    pairs with a label (default: where every row of both is finite).
    Returns salient (N,) bool (False where not valid) and error_m (N,) ``d_est - |d_true|`` of row 0
    (NaN where not valid).
    """
    raw_true, raw_est = np.asarray(true_m), np.asarray(est_m)
    if raw_true.ndim not in (1, 2) or raw_true.dtype.kind not in "iuf":
        raise TrainingInputError(f"true_m: expected numbers of shape (N,) or (F, N), got {raw_true.shape}")
    if raw_est.shape != raw_true.shape or raw_est.dtype.kind not in "iuf":
        raise TrainingInputError(f"est_m: expected shape {raw_true.shape} (numbers), got {raw_est.shape}")
    true = np.atleast_2d(raw_true.astype(np.float64))
    est = np.atleast_2d(raw_est.astype(np.float64))
    scale = np.asarray(factors, dtype=np.float64)
    if scale.shape != (true.shape[0],) or not (scale > 0).all():
        raise TrainingInputError(f"odom_error_labels: need {true.shape[0]} factors > 0, got {list(factors)}")
    n = true.shape[1]
    finite = (np.isfinite(true) & np.isfinite(est)).all(axis=0)
    ok = finite if valid is None else _vector("valid", valid, n, kind="b").astype(bool)
    if (ok & ~finite).any():
        raise TrainingInputError(
            f"odom_error_labels: {int((ok & ~finite).sum())} valid pairs have a non-finite value"
        )
    if not max_error_m > 0:
        raise TrainingInputError(f"odom_error_labels: max_error_m must be > 0, got {max_error_m}")
    error = np.full(n, np.nan)
    error[ok] = est[0, ok] - np.abs(true[0, ok])
    salient = np.zeros(n, bool)
    within = np.abs(est[:, ok] - np.abs(true[:, ok])) < max_error_m * scale[:, None]
    salient[ok] = within.all(axis=0)
    return salient, error


def pair_trace_spans(
    trace_t_ns: np.ndarray, t_prev_ns: np.ndarray, t_curr_ns: np.ndarray, *, window_traces: int
) -> tuple[np.ndarray, np.ndarray]:
    """Index ranges ``[start, stop)`` (N,) of the traces a pair's two windows cover.

    trace_t_ns (T,) increasing stamps of every trace; t_prev_ns, t_curr_ns (N,) the window
    stamps (the centre-trace stamps of `gpr_preproc.bscan.window_stamp_ns`). The window with
    stamp t starts ``W // 2`` traces before the first trace at or after t.
    """
    t = _vector("trace_t_ns", trace_t_ns).astype(np.int64)
    t0 = _vector("t_prev_ns", t_prev_ns).astype(np.int64)
    t1 = _vector("t_curr_ns", t_curr_ns, t0.size).astype(np.int64)
    half = window_traces // 2
    start = np.searchsorted(t, t0, side="left") - half
    stop = np.searchsorted(t, t1, side="left") - half + window_traces
    return np.clip(start, 0, t.size), np.clip(stop, 0, t.size)


def reflector_snr(
    trace_t_ns: np.ndarray,
    reflector_energy: np.ndarray,
    t_prev_ns: np.ndarray,
    t_curr_ns: np.ndarray,
    *,
    noise_sigma_counts: float,
    samples_per_trace: int,
    window_traces: int,
) -> np.ndarray:
    """The ``reflector_energy`` rule's SNR (N,) of N pairs (see the module doc).

    trace_t_ns (T,), reflector_energy (T,) [counts^2] per trace (a `gpr_sim.truth.Truth`'s
    ``trace_t_ns`` and ``trace_reflector_energy``); t_prev_ns, t_curr_ns (N,) window stamps.
    """
    energy = _vector("reflector_energy", reflector_energy, np.asarray(trace_t_ns).size).astype(np.float64)
    if not noise_sigma_counts > 0 or samples_per_trace < 1:
        raise TrainingInputError(
            f"reflector_snr: need noise_sigma_counts > 0 and samples_per_trace >= 1, got "
            f"{noise_sigma_counts}, {samples_per_trace}"
        )
    start, stop = pair_trace_spans(trace_t_ns, t_prev_ns, t_curr_ns, window_traces=window_traces)
    cum = np.concatenate([[0.0], np.cumsum(energy)])
    count = np.maximum(stop - start, 1)
    mean = (cum[stop] - cum[start]) / count
    snr = mean / (noise_sigma_counts**2 * samples_per_trace)
    return np.where(stop > start, snr, np.nan)


def reflector_energy_labels(snr: np.ndarray, *, min_snr: float) -> np.ndarray:
    """The ``reflector_energy`` rule: salient (N,) where ``snr > min_snr`` (NaN: not salient)."""
    s = _vector("snr", snr).astype(np.float64)
    return np.nan_to_num(s, nan=-np.inf) > min_snr


@dataclass(frozen=True)
class ClassBalance:
    """How many labelled pairs, and how many of them salient."""

    n_pairs: int
    n_salient: int

    @property
    def salient_fraction(self) -> float:
        return self.n_salient / self.n_pairs if self.n_pairs else float("nan")


def class_balance(
    salient: np.ndarray, site: Sequence[str] | np.ndarray, *, mask: np.ndarray | None = None
) -> dict[str, ClassBalance]:
    """Per site (sorted) and ``"overall"``: the class balance of the labels ``salient`` (N,) over ``mask``."""
    lab = _vector("salient", salient, kind="b").astype(bool)
    sites = _vector("site", np.asarray(site, dtype=object), lab.size, kind="o")
    keep = np.ones(lab.size, bool) if mask is None else _vector("mask", mask, lab.size, kind="b").astype(bool)
    out = {}
    for name in sorted(set(sites[keep].tolist())):
        sel = keep & (sites == name)
        out[name] = ClassBalance(int(sel.sum()), int(lab[sel].sum()))
    out["overall"] = ClassBalance(int(keep.sum()), int(lab[keep].sum()))
    return out


def fold_of_sequences(names: Sequence[str], sites: Sequence[str], *, folds: int) -> np.ndarray:
    """Cross-fitting fold (S,) of S sequences: their rank by name within their site, modulo ``folds``.

    Benchmark folder names start with the sequence's start time, which the seed fixes, so the
    folds are fixed by the seeds; with 4 sequences per site and 2 folds each fold has 2 per site.
    LabelError when a fold would lack a site that other folds have (too few sequences).
    """
    if len(names) != len(sites):
        raise TrainingInputError(f"fold_of_sequences: {len(names)} names but {len(sites)} sites")
    if folds < 2:
        raise TrainingInputError(f"fold_of_sequences: need at least 2 folds, got {folds}")
    fold = np.zeros(len(names), dtype=np.int64)
    for site in sorted(set(sites)):
        members = sorted((n, i) for i, (n, s) in enumerate(zip(names, sites, strict=True)) if s == site)
        if len(members) < folds:
            raise LabelError(
                f"cross-fitting: site {site} has {len(members)} sequences, fewer than the {folds} folds "
                "(every fold needs every site)"
            )
        for rank, (_, i) in enumerate(members):
            fold[i] = rank % folds
    return fold
