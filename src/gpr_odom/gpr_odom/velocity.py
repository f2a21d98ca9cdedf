"""From a pair's distance to a forward-velocity observation: speed, stamp, variance, direction.

- Speed: ``v = d / dt`` with ``dt`` the time between the two window stamps; stamped at the
  interval midpoint ``t_prev + (t_curr - t_prev) // 2``.
- Variance model of the distance: ``var_d = floor_m2 + (rel * d)^2`` (a floor for the standing
  cart and textureless windows, a part growing with the distance: the per-site scale error of
  the wave speed), fitted by non-negative least squares to the squared residuals of the
  validation pairs (`fit_variance_model`). The speed's variance is ``var_d / dt^2``.
- Stretch of the distance (optional, `ReadingStretch`): a network trained on the squared error reads the
  mean distance given the pair, drawn towards its common training distances (slope of estimate on truth
  below 1); a factor graph wants an error that does not depend on the truth. ``d' = max(0, p + (d - p) / s)``
  undoes a slope s about the pivot p, both fitted on held-out pairs (`fit_reading_stretch`).
- Direction: a B-scan pair shows how far, not which way (backward motion gives the mirrored
  picture), so the sign is the sign of the wheel encoder's displacement over the same
  interval (`WheelDirection` for the node, `direction_from_displacement` offline), + when the
  cart stands.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from gpr_odom.errors import OdomInputError


@dataclass(frozen=True)
class VarianceModel:
    """``var_d = floor_m2 + (rel * d)^2`` for a distance d in metres."""

    floor_m2: float
    rel: float

    def variance_m2(self, dist_m: np.ndarray | float) -> np.ndarray | float:
        """Variance of the distance estimate(s) [m^2], same shape as ``dist_m``."""
        return self.floor_m2 + (self.rel * np.asarray(dist_m, dtype=np.float64)) ** 2

    def to_list(self) -> list[float]:
        return [float(self.floor_m2), float(self.rel)]

    @classmethod
    def from_list(cls, values: list[float]) -> VarianceModel:
        if len(values) != 2 or not all(np.isfinite(values)) or values[0] <= 0 or values[1] < 0:
            raise OdomInputError(f"variance model must be [floor_m2 > 0, rel >= 0], got {values!r}")
        return cls(float(values[0]), float(values[1]))


def fit_variance_model(
    pred_m: np.ndarray, true_m: np.ndarray, *, min_floor_m2: float = 1e-6
) -> VarianceModel:
    """Fit `VarianceModel` to validation pairs: predicted (N,) and true (N,) unsigned distances [m].

    Least squares of ``r^2 = a + b d^2`` (r the residual, d the prediction) with a, b >= 0;
    ``floor_m2 = max(a, min_floor_m2)``, ``rel = sqrt(b)``.
    """
    pred = np.asarray(pred_m, dtype=np.float64)
    true = np.asarray(true_m, dtype=np.float64)
    if pred.shape != true.shape or pred.ndim != 1 or pred.size < 2:
        raise OdomInputError(
            f"fit_variance_model: need two equal 1-D arrays of >= 2, got {pred.shape} {true.shape}"
        )
    r2 = (pred - true) ** 2
    design = np.stack([np.ones_like(pred), pred**2], axis=1)
    (a, b), _ = nnls(design, r2)
    return VarianceModel(max(float(a), min_floor_m2), float(np.sqrt(b)))


@dataclass(frozen=True)
class ReadingStretch:
    """``d' = max(0, pivot_m + (d - pivot_m) / slope)`` for a distance estimate d in metres: a reader whose
    estimates follow the truth with ``slope`` < 1 about ``pivot_m`` is stretched back to slope 1 there."""

    slope: float
    pivot_m: float

    def apply(self, dist_m: np.ndarray | float) -> np.ndarray:
        """Stretched distance(s) [m], same shape as ``dist_m``."""
        d = np.asarray(dist_m, dtype=np.float64)
        return np.maximum(self.pivot_m + (d - self.pivot_m) / self.slope, 0.0)

    def to_list(self) -> list[float]:
        return [float(self.slope), float(self.pivot_m)]

    @classmethod
    def from_list(cls, values: list[float]) -> ReadingStretch:
        if len(values) != 2 or not all(np.isfinite(values)) or values[0] <= 0 or values[1] < 0:
            raise OdomInputError(f"reading stretch must be [slope > 0, pivot_m >= 0], got {values!r}")
        return cls(float(values[0]), float(values[1]))


def least_squares_slope(est_m: np.ndarray, true_m: np.ndarray) -> float:
    """The least-squares slope (with an intercept) of estimates (N,) on their true values (N,); NaN when the
    truth does not vary."""
    est, true = np.asarray(est_m, dtype=np.float64), np.asarray(true_m, dtype=np.float64)
    tc = true - true.mean() if true.size else true
    den = float(np.sum(tc * tc))
    return float(np.sum((est - est.mean()) * tc)) / den if den > 0 else float("nan")


def fit_reading_stretch(pred_m: np.ndarray, true_m: np.ndarray) -> ReadingStretch:
    """`ReadingStretch` from held-out moving pairs, predicted (N,) and true (N,) unsigned distances [m]: the
    least-squares slope of prediction on truth (`least_squares_slope`), about the mean prediction (so the pairs'
    summed estimate, and with it the site's scale, is kept)."""
    pred = np.asarray(pred_m, dtype=np.float64)
    true = np.asarray(true_m, dtype=np.float64)
    if pred.shape != true.shape or pred.ndim != 1 or pred.size < 2 or not np.any(true != true[0]):
        raise OdomInputError(
            f"fit_reading_stretch: need two equal 1-D arrays of >= 2 with varying truth, got {pred.shape} {true.shape}"
        )
    slope = least_squares_slope(pred, true)
    if not slope > 0:
        raise OdomInputError(f"fit_reading_stretch: the estimates do not rise with the truth (slope {slope:.3g})")
    return ReadingStretch(slope, float(pred.mean()))


@dataclass(frozen=True)
class GprVelocity:
    """One forward-speed observation: ``v_fwd_mps`` at ``t_ns`` (the midpoint of [t_start_ns,
    t_end_ns]), its variance, and the distance it came from."""

    t_ns: int
    t_start_ns: int
    t_end_ns: int
    v_fwd_mps: float
    variance_m2ps2: float
    dist_m: float

    @property
    def dt_s(self) -> float:
        return (self.t_end_ns - self.t_start_ns) * 1e-9


def velocity_from_distance(dist_m: float, variance_m2: float, t_prev_ns: int, t_curr_ns: int) -> GprVelocity:
    """The observation of a signed distance over [t_prev_ns, t_curr_ns]; OdomInputError if dt <= 0."""
    t0, t1 = int(t_prev_ns), int(t_curr_ns)
    if t1 <= t0:
        raise OdomInputError(f"pair interval must be positive, got t_prev {t0} ns >= t_curr {t1} ns")
    if not (np.isfinite(dist_m) and np.isfinite(variance_m2) and variance_m2 > 0):
        raise OdomInputError(
            f"distance {dist_m!r} m and variance {variance_m2!r} m^2 must be finite, variance > 0"
        )
    dt_s = (t1 - t0) * 1e-9
    return GprVelocity(
        t_ns=t0 + (t1 - t0) // 2,
        t_start_ns=t0,
        t_end_ns=t1,
        v_fwd_mps=float(dist_m) / dt_s,
        variance_m2ps2=float(variance_m2) / dt_s**2,
        dist_m=float(dist_m),
    )


def direction_from_displacement(wheel_m: np.ndarray | float, *, still_m: float = 1e-3) -> np.ndarray:
    """+1 / -1 per interval from the wheel encoder's displacement: -1 below ``-still_m``, else +1."""
    return np.where(np.asarray(wheel_m, dtype=np.float64) < -still_m, -1.0, 1.0)


class WheelDirection:
    """Direction of travel over an interval, from a bounded history of wheel speeds.

    ``push(t_ns, v_mps)`` adds a sample (stamps must increase); ``direction(t0, t1)`` integrates
    the piecewise-linear speed over [t0, t1] and returns +1 / -1 (+1 when the displacement is
    within ``still_m`` of 0), or None when the history does not cover the interval.
    """

    def __init__(self, *, history_s: float, still_m: float = 1e-3) -> None:
        self.history_ns = int(history_s * 1e9)
        self.still_m = still_m
        self._t: deque[int] = deque()
        self._v: deque[float] = deque()

    def __len__(self) -> int:
        return len(self._t)

    @property
    def last_stamp_ns(self) -> int | None:
        return self._t[-1] if self._t else None

    def clear(self) -> None:
        self._t.clear()
        self._v.clear()

    def push(self, t_ns: int, v_mps: float) -> None:
        """Add one sample; OdomInputError for a non-finite speed or a stamp that does not increase."""
        if not np.isfinite(v_mps):
            raise OdomInputError(f"wheel speed {v_mps!r} is not finite")
        if self._t and t_ns <= self._t[-1]:
            raise OdomInputError(f"wheel stamp {t_ns} ns does not increase (last {self._t[-1]} ns)")
        self._t.append(int(t_ns))
        self._v.append(float(v_mps))
        while len(self._t) > 2 and self._t[1] < self._t[-1] - self.history_ns:
            self._t.popleft()
            self._v.popleft()

    def displacement_m(self, t0_ns: int, t1_ns: int) -> float | None:
        """Integral of the speed over [t0_ns, t1_ns] [m], or None when not covered."""
        if len(self._t) < 2 or t0_ns < self._t[0] or t1_ns > self._t[-1] or t1_ns < t0_ns:
            return None
        t = np.fromiter(self._t, dtype=np.int64)
        v = np.fromiter(self._v, dtype=np.float64)
        inner = (t > t0_ns) & (t < t1_ns)
        ts = np.concatenate([[t0_ns], t[inner], [t1_ns]])
        x = (t - t0_ns).astype(np.float64)
        vs = np.interp((ts - t0_ns).astype(np.float64), x, v)
        return float(np.sum(0.5 * (vs[1:] + vs[:-1]) * np.diff(ts) * 1e-9))

    def direction(self, t0_ns: int, t1_ns: int) -> float | None:
        """+1 or -1 over [t0_ns, t1_ns], or None when the history does not cover it."""
        d = self.displacement_m(t0_ns, t1_ns)
        if d is None:
            return None
        return -1.0 if d < -self.still_m else 1.0
