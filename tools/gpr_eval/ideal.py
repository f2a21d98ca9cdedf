"""The best reader of a B-scan pair, made from a generated sequence's truth sidecar (analysis only).

A pair can show the speed only through the echoes of the reflectors its block of traces passes: the
k + W traces from half a window before its first window stamp to half a window after its second. Two
limits follow that no reader of a pair can beat. Where the block's reflector echoes are under the
noise even for a matched filter (`pair_snr` below `EMPTY_SNR`) it cannot read anything; elsewhere the
most it can know is the cart's mean speed over the block, not over the pair's own interval
(`block_mean_m`). `ideal_pairs` is that reader: it says what GPR fusion could gain from any pair
reader at all (``EvalConfig.gpr_source: ideal``, ``analyses/gpr_oracle.py``), and ``analyses/
gpr_floor.py`` gives its per-pair floors.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gpr_eval.errors import EvalError

if TYPE_CHECKING:
    from gpr_eval.pairs import PairTable
    from gpr_sim.truth import Truth

EMPTY_SNR = 1.0
"""A pair whose block's reflector echoes reach a matched-filter SNR below this is empty: unreadable."""
MIN_SIGMA_M = 1e-3
"""Floor of the ideal reader's reported sigma per pair."""


def sequence_truth(folder: str | Path) -> Truth:
    """The truth sidecar of a generated sequence; EvalError naming the file on a real one."""
    from gpr_sim.truth import load_truth, truth_path

    if not truth_path(folder).is_file():
        raise EvalError(f"{truth_path(folder)}: no truth sidecar; the ideal GPR reader (gpr_source ideal) needs a "
                        "generated sequence")
    return load_truth(folder)


def _block_bounds(truth: Truth, t_prev_ns: np.ndarray, t_curr_ns: np.ndarray,
                  half_window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    t = truth.trace_t_ns
    ip, ic = np.searchsorted(t, t_prev_ns), np.searchsorted(t, t_curr_ns)
    return ip, ic, np.clip(ip - half_window, 0, t.size), np.clip(ic + half_window, 0, t.size)


def pair_snr(truth: Truth, t_prev_ns: np.ndarray, t_curr_ns: np.ndarray, half_window: int) -> np.ndarray:
    """Matched-filter SNR (N,) of the reflector echoes of the pairs whose window stamps are ``t_prev_ns``,
    ``t_curr_ns`` (N,): the noise-free reflector energy of the traces from half a window before the first
    stamp to half a window after the second, over the white noise's variance per sample."""
    energy = truth.trace_reflector_energy / float(truth.noise_sigma_counts) ** 2
    _, _, lo, hi = _block_bounds(truth, t_prev_ns, t_curr_ns, half_window)
    csum = np.concatenate([[0.0], np.cumsum(energy)])
    return csum[hi] - csum[lo]


def block_mean_m(truth: Truth, t_prev_ns: np.ndarray, t_curr_ns: np.ndarray, half_window: int) -> np.ndarray:
    """The pair's displacement (N,) [m] if the cart kept, between the window stamps, the mean speed it had over
    the pair's whole block (half a window before the first stamp to half a window after the second)."""
    s = truth.trace_abs_dist_m
    ip, ic, lo, hi = _block_bounds(truth, t_prev_ns, t_curr_ns, half_window)
    lo, hi = np.minimum(lo, s.size - 1), np.minimum(hi, s.size - 1)
    return (s[hi] - s[lo]) / np.maximum(hi - lo, 1) * (ic - ip)


def ideal_pairs(table: PairTable, truth: Truth, *, half_window: int) -> PairTable:
    """The table with GPR-OdomNet's distances replaced by the best reader of a pair's: `block_mean_m` on the
    labelled pairs that are not empty, NaN (never fused) on the others. It reports one variance for all its
    pairs, the mean squared error of its distances against the labels over the sequence (what a variance model
    fitted to its residuals would say; at least ``MIN_SIGMA_M`` squared)."""
    read = (pair_snr(truth, table.t_prev_ns, table.t_curr_ns, half_window) >= EMPTY_SNR) & table.valid \
        & np.isfinite(table.true_m)
    dist = np.where(read, np.abs(block_mean_m(truth, table.t_prev_ns, table.t_curr_ns, half_window)), np.nan)
    err = dist[read] - np.abs(table.true_m[read])
    var = max(float(np.mean(err**2)) if err.size else 0.0, MIN_SIGMA_M**2)
    return dataclasses.replace(table, dist_m=dist, variance_m2=np.full(len(table), var))
