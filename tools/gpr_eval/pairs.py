"""The B-scan pairs of a sequence: when the graph would emit them, what the networks say, labels.

Emission (the preproc node): pair m >= 1 of a gap-free segment has its current window on the
segment's traces ``[m k, m k + W)``; it is complete once trace ``m k + W - 1 + L`` has arrived
(L = `gpr_preproc.lookahead_traces`), so the push of that trace emits it. A pair that needs
traces beyond its segment's end is emitted when the segment is finished: by the first trace
after the gap, or by the node's idle flush (no trace for longer than the gap threshold,
checked every ``preproc_idle_check_s``), whichever comes first. The flush needs the clock to
move: after the bag's last message it never comes, so such pairs are never emitted (stamp -1).

Direction (the odom node): the sign of the wheel encoder's displacement over the pair
interval, integrated from the wheel speeds received so far (`gpr_odom.velocity.WheelDirection`,
same history length), looked up when the pair is processed; a pair whose interval that history
does not cover gets sign 0 and is not fused (the node drops it as ``no_wheel_direction``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import zlib
from dataclasses import dataclass

import numpy as np

from gpr_eval.config import ORACLE_VARIANCES
from gpr_eval.errors import EvalError
from gpr_eval.feed import GprObservations
from gpr_odom.errors import OdomInputError
from gpr_odom.velocity import WheelDirection, direction_from_displacement, velocity_from_distance
from gpr_preproc import PreprocConfig, lookahead_traces
from gpr_preproc.bscan import window_starts
from gpr_preproc.traces import segment_bounds

NEVER = -1


def emission_stamps(
    t_ns: np.ndarray, cfg: PreprocConfig, *, end_ns: int, idle_check_s: float = 0.1
) -> np.ndarray:
    """Stamps ``(P,)`` at which the preproc node emits each pair of `make_pairs` (NEVER: not at all).

    ``t_ns`` (N,) are the stamps of the traces the preprocessor keeps (increasing), ``end_ns``
    the stamp of the bag's last message (the clock stops there).
    """
    t = np.asarray(t_ns, dtype=np.int64)
    W, L = cfg.window_traces, lookahead_traces(cfg)
    idle_ns = cfg.gap_threshold_ns + int(round(idle_check_s * 1e9))
    out: list[int] = []
    bounds = segment_bounds(t, cfg)
    for s, (start, stop) in enumerate(bounds):
        idle_flush = int(t[stop - 1]) + idle_ns
        flush_ns = idle_flush if idle_flush <= end_ns else NEVER
        if s + 1 < len(bounds):
            after_gap = int(t[bounds[s + 1][0]])
            flush_ns = after_gap if flush_ns == NEVER else min(flush_ns, after_gap)
        for m, w0 in enumerate(window_starts(stop - start, cfg)):
            if m == 0:
                continue
            last = w0 + W - 1 + L
            out.append(int(t[start + last]) if last < stop - start else flush_ns)
    return np.array(out, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class PairTable:
    """Every pair of a sequence (P of them) and what is known about it. Arrays (P,).

    ``t_prev_ns``/``t_curr_ns`` window stamps, ``t_emit_ns`` emission stamp (NEVER = -1);
    ``dist_m`` GPR-OdomNet's unsigned distance and ``variance_m2`` its variance (NaN without a
    model); ``sign`` the online direction (+1/-1, 0 = none); ``scores``/``salient`` per gate
    variant; labels: ``true_m`` signed total-station distance (NaN unlabelled), ``wheel_m``
    the encoder's displacement, ``valid``; ``readers`` the unsigned distances of readers that are
    evaluated but not fused: ``model_based`` (`gpr_odom.focus`, 0 where it reads nothing) and
    ``odomnet_paper`` (GPR-OdomNet with the paper's architecture), each where it was run.
    """

    pair_index: np.ndarray
    t_prev_ns: np.ndarray
    t_curr_ns: np.ndarray
    t_emit_ns: np.ndarray
    dist_m: np.ndarray
    variance_m2: np.ndarray
    sign: np.ndarray
    scores: dict[str, np.ndarray]
    salient: dict[str, np.ndarray]
    true_m: np.ndarray
    wheel_m: np.ndarray
    valid: np.ndarray
    readers: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.pair_index.size)

    @property
    def signed_m(self) -> np.ndarray:
        """The GPR displacement with its direction: the online sign, else the encoder's (for metrics)."""
        fallback = direction_from_displacement(np.nan_to_num(self.wheel_m))
        return np.where(self.sign != 0, self.sign, fallback) * self.dist_m

    def reader_signed_m(self, name: str) -> np.ndarray:
        """A reader's displacement with the same direction as `signed_m` (NaN where it was not run)."""
        if name not in self.readers:
            return np.full(len(self), np.nan)
        fallback = direction_from_displacement(np.nan_to_num(self.wheel_m))
        return np.where(self.sign != 0, self.sign, fallback) * self.readers[name]


def online_directions(
    t_prev_ns: np.ndarray,
    t_curr_ns: np.ndarray,
    t_process_ns: np.ndarray,
    wheel_t_ns: np.ndarray,
    wheel_v_mps: np.ndarray,
    *,
    history_s: float,
) -> np.ndarray:
    """Direction ``(P,)`` +1/-1 (0: not covered) of each interval, looked up at ``t_process_ns``.

    The wheel speeds ``(M,)`` arrive in stamp order into one `WheelDirection`, as in the odom
    node; the lookup of pair i sees the samples stamped up to ``t_process_ns[i]`` (never for
    NEVER).
    """
    n = np.asarray(t_prev_ns).size
    out = np.zeros(n)
    order = np.argsort(np.asarray(t_process_ns), kind="stable")
    direction = WheelDirection(history_s=history_s)
    wt, wv = np.asarray(wheel_t_ns).tolist(), np.asarray(wheel_v_mps).tolist()
    j = 0
    for i in order.tolist():
        when = int(t_process_ns[i])
        if when == NEVER:
            continue
        while j < len(wt) and wt[j] <= when:
            last = direction.last_stamp_ns
            if last is not None and wt[j] < last - 1_000_000_000:
                direction.clear()  # the node's reaction to a stamp far back (a restarted stream)
            with contextlib.suppress(OdomInputError):  # the node drops such a sample too
                direction.push(wt[j], wv[j])
            j += 1
        d = direction.direction(int(t_prev_ns[i]), int(t_curr_ns[i]))
        out[i] = 0.0 if d is None else d
    return out


ORACLE_MIN_SIGMA_M = 1e-3


def oracle_pairs(table: PairTable, *, bias: float, noise_m: float, seed: int, name: str = "",
                 variance: str = "claimed") -> PairTable:
    """The table with GPR-OdomNet's distances replaced by an oracle made from the labels (analysis only).

    Distance ``|true_m| (1 + bias) + N(0, noise_m²)`` (unlabelled pairs: NaN, never fused). Reported variance
    (``variance``): "claimed" ``max(noise_m, ORACLE_MIN_SIGMA_M)²``, a reader blind to its own bias; "calibrated"
    ``noise_m² + (bias · |true_m|)²`` (at least ``ORACLE_MIN_SIGMA_M²``), what a variance model fitted to the
    reader's residuals would say. The noise draw depends on ``seed`` and ``name`` (the sequence), so every mode
    and graph variant of one sequence sees the same oracle.
    """
    if variance not in ORACLE_VARIANCES:
        raise EvalError(f"oracle variance must be one of {ORACLE_VARIANCES}, got {variance!r}")
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode())])
    noise = rng.normal(0.0, 1.0, len(table)) * noise_m
    dist = np.abs(table.true_m) * (1.0 + bias) + noise
    dist = np.where(table.valid & np.isfinite(table.true_m), dist, np.nan)
    if variance == "claimed":
        var = np.full(len(table), max(noise_m, ORACLE_MIN_SIGMA_M) ** 2)
    else:
        var = np.maximum(noise_m**2 + (bias * np.nan_to_num(np.abs(table.true_m))) ** 2, ORACLE_MIN_SIGMA_M**2)
    return dataclasses.replace(table, dist_m=dist, variance_m2=var)


def observations(table: PairTable, use: np.ndarray, *, latency_s: float) -> GprObservations:
    """The GPR observations of the pairs ``use`` (P,) bool that the graph emits and can sign."""
    sel = np.flatnonzero(np.asarray(use, bool) & (table.t_emit_ns != NEVER) & (table.sign != 0)
                         & np.isfinite(table.dist_m))
    latency_ns = int(round(latency_s * 1e9))
    arrival, t0, t1, v, var = [], [], [], [], []
    for i in sel.tolist():
        try:
            vel = velocity_from_distance(table.sign[i] * table.dist_m[i], table.variance_m2[i],
                                         int(table.t_prev_ns[i]), int(table.t_curr_ns[i]))
        except OdomInputError:
            continue  # the node drops it ("estimate_failed")
        arrival.append(int(table.t_emit_ns[i]) + latency_ns)
        t0.append(vel.t_start_ns)
        t1.append(vel.t_end_ns)
        v.append(vel.v_fwd_mps)
        var.append(vel.variance_m2ps2)
    return GprObservations(
        arrival_ns=np.array(arrival, dtype=np.int64),
        t_start_ns=np.array(t0, dtype=np.int64),
        t_end_ns=np.array(t1, dtype=np.int64),
        v_fwd_mps=np.array(v, dtype=np.float64),
        variance_m2ps2=np.array(var, dtype=np.float64),
    )
