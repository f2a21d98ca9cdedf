"""The model-based GPR speed reader: the distance per trace that best focuses a block's diffractions.

No training. A point reflector (or a bar crossed at a right angle) at depth d, passed at a distance
per trace delta, appears in a trace-indexed B-scan as the hyperbola

    t(j) = sqrt(t0^2 + (2 * delta * (j - j0) / v)^2),

with t counted from the transmit time, t0 its apex time, j0 its apex trace and v the medium's wave
speed. In squared time tau = t^2 every hyperbola, at any depth, is the same parabola
``tau = tau0 + kappa * (j - j0)^2`` with ``kappa = (2 * delta / v)^2``. A diffraction stack for one
candidate delta (summing the block along that parabola at every apex) is then one 2-D convolution,
done as an FFT product with a precomputed operator. At the true delta the hyperbolas collapse to
points: the stack is sparse, and its kurtosis peaks. Scanning a grid of candidates gives a focus
curve; its peak (refined between grid points) is the reading. The confidence is the peak over the
kurtosis of the stack along the mirrored parabola at the same candidate (which noise follows as
well as any, and no diffraction), less 1. This is the velocity analysis of GPR migration, run
with the wave speed known and the antenna speed unknown.

The block is a pair's prev window followed by the last k traces of curr (``k + W`` traces), less
its mean trace (flat events carry no speed), each row divided by its own noise level (the SEC gain
lifts the noise with depth). A block with no diffraction focuses nowhere: its confidence falls
below a floor (chosen on the standing blocks of training sequences) and the reading is "none"
(distance 0), which is also what a standing cart gives. Only the ratio delta / v is observable,
so the reading inherits the wave speed's error as a scale error.

Shapes: windows ``(R, W)`` (rows depth samples, columns traces, oldest first); blocks ``(R, N)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.fft

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError
from gpr_odom.errors import OdomInputError

#: The sites' mean wave speeds [m/ns] (gates_g, nsh_b, nsh_h): the material the reader assumes.
SITE_WAVE_SPEEDS_MPNS = {"gates_g": 0.112, "nsh_b": 0.096, "nsh_h": 0.104}
DEFAULT_WAVE_SPEED_MPNS = 0.104


@dataclass(frozen=True)
class FocusConfig(Config):
    """The model-based reader (`FocusReader`): the physics it assumes and the scan it runs."""

    component: ClassVar[str] = "gpr_odom_focus"

    wave_speed_mpns: float = param(
        DEFAULT_WAVE_SPEED_MPNS, "wave speed of the ground; the reading scales one to one with it "
        "(`FocusConfig.for_site` takes the site's)", unit="m/ns", lo=0.01, hi=0.3,
    )
    sample_interval_ns: float = param(0.2, "fast-time sample interval", unit="ns", lo=0.001, hi=10.0)
    time_zero_row: float = param(
        7.5, "row of the transmit time in a preprocessed window: the preprocessing puts the air wave's peak "
        "on zero_time_sample (10), and the air wave crosses the 0.15 m antenna separation 0.5 ns (2.5 rows) "
        "after the transmit", unit="rows", lo=-100.0, hi=4096.0,
    )
    t_min_ns: float = param(2.0, "earliest two-way time scanned (after the direct waves)", unit="ns",
                            lo=0.0, hi=1000.0)
    t_max_ns: float = param(24.0, "latest two-way time scanned (deeper echoes are noise after the gain)",
                            unit="ns", lo=0.1, hi=1000.0)
    tau_step_ns2: float = param(2.0, "grid step of squared time", unit="ns^2", lo=0.01, hi=100.0)
    delta_min_m: float = param(0.003, "smallest distance per trace scanned", unit="m", lo=1e-4, hi=1.0)
    delta_max_m: float = param(0.08, "largest distance per trace scanned", unit="m", lo=1e-4, hi=1.0)
    n_candidates: int = param(32, "candidate distances per trace, log-spaced", unit="-", lo=4, hi=512)
    half_traces: int = param(
        24, "most traces stacked on each side of an apex (all candidates stack this many with aperture_m 0)",
        unit="traces", lo=1, hi=1024,
    )
    aperture_m: float = param(
        0.6, "each candidate stacks the traces within this distance of the apex, clipped to min_half_traces.."
        "half_traces (the beam sees about this far; a fast candidate's parabola leaves the image beyond it); "
        "0 = half_traces for every candidate", unit="m", lo=0.0, hi=5.0,
    )
    min_half_traces: int = param(6, "fewest traces on each side with aperture_m", unit="traces", lo=1, hi=1024)
    confidence_floor: float = param(
        1.0, "a reading whose confidence (the focus peak over the mirrored stack's kurtosis there, less 1) is "
        "below this is 'none' (distance 0); chosen so that the standing blocks of training sequences stay "
        "below it", unit="-", lo=0.0, hi=100.0,
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.t_min_ns < self.t_max_ns:
            raise ConfigError(f"{self.component}.t_max_ns: must exceed t_min_ns ({self.t_min_ns})")
        if not self.delta_min_m < self.delta_max_m:
            raise ConfigError(f"{self.component}.delta_max_m: must exceed delta_min_m ({self.delta_min_m})")

    @classmethod
    def for_site(cls, site: str | None, **overrides: object) -> FocusConfig:
        """The config with the site's wave speed (the default speed for an unknown site)."""
        speed = SITE_WAVE_SPEEDS_MPNS.get(site or "", DEFAULT_WAVE_SPEED_MPNS)
        return cls(**{"wave_speed_mpns": speed, **overrides})

    def candidates_m(self) -> np.ndarray:
        """The scanned distances per trace (n_candidates,) [m], ascending."""
        return np.geomspace(self.delta_min_m, self.delta_max_m, self.n_candidates)


@dataclass(frozen=True)
class FocusReading:
    """One block's reading: ``delta_m`` distance per trace (0 when none), the refined peak whatever the
    confidence (``peak_delta_m``), the ``confidence`` and the focus ``curve`` (n_candidates,)."""

    delta_m: float
    peak_delta_m: float
    confidence: float
    curve: np.ndarray

    @property
    def read(self) -> bool:
        """Whether the block was read (confidence above the floor)."""
        return self.delta_m > 0.0


def pair_block(prev: np.ndarray, curr: np.ndarray, step_traces: int) -> np.ndarray:
    """The ``(R, W + k)`` block of traces a pair spans: prev, then the last k traces of curr."""
    if prev.shape != curr.shape or prev.ndim != 2:
        raise OdomInputError(f"prev {prev.shape} and curr {curr.shape} must be equal (R, W) windows")
    if not 0 < step_traces <= prev.shape[1]:
        raise OdomInputError(f"step_traces {step_traces} must be in 1..{prev.shape[1]}")
    return np.concatenate([prev, curr[:, prev.shape[1] - step_traces :]], axis=1)


def whiten(block: np.ndarray) -> np.ndarray:
    """The block ``(R, N)`` less its mean trace, each row over its robust noise level (second differences
    along the track), floored at 0.2 of the median row's."""
    x = np.asarray(block, dtype=np.float64)
    x = x - x.mean(axis=1, keepdims=True)
    if x.shape[1] < 3:
        return x
    sigma = np.median(np.abs(np.diff(x, n=2, axis=1)), axis=1)
    floor = 0.2 * float(np.median(sigma)) + 1e-12
    return x / np.maximum(sigma, floor)[:, None]


class FocusReader:
    """Scans one block's focus over the candidate distances per trace (see the module docstring).

    The operators depend on the block width only; they are built once per width and kept.
    """

    def __init__(self, cfg: FocusConfig | None = None, *, rows: int = 201) -> None:
        self.cfg = cfg if cfg is not None else FocusConfig()
        c = self.cfg
        self.rows = rows
        t_row = (np.arange(rows) - c.time_zero_row) * c.sample_interval_ns
        self.tau = np.arange(c.t_min_ns**2, c.t_max_ns**2 + 0.5 * c.tau_step_ns2, c.tau_step_ns2)
        if t_row[-1] < c.t_max_ns:
            raise ConfigError(f"{c.component}.t_max_ns: {c.t_max_ns} ns is beyond the window's last row "
                              f"({t_row[-1]:.2f} ns after the transmit)")
        self._resample = interp_matrix(t_row, np.sqrt(self.tau))  # (T, R)
        # each nanosecond of two-way time counts equally: a tau row spans tau_step / (2 t) ns
        self._row_weight = 1.0 / np.sqrt(self.tau)
        self.candidates_m = c.candidates_m()
        self._ops: dict[int, tuple[np.ndarray, int, int]] = {}

    def _operators(self, n_traces: int) -> tuple[np.ndarray, int, int]:
        """rfft2 spectra of the stacking operators (2, C, T', N'//2 + 1), focusing and mirrored, and the
        padded shape T', N'."""
        if n_traces in self._ops:
            return self._ops[n_traces]
        c = self.cfg
        half = np.full(self.candidates_m.size, c.half_traces)
        if c.aperture_m > 0:
            half = np.clip(np.ceil(c.aperture_m / self.candidates_m), c.min_half_traces, c.half_traces).astype(int)
        kappa = (2.0 * self.candidates_m / c.wave_speed_mpns) ** 2  # ns^2 per trace^2
        reach = int(np.ceil(np.max(kappa * half**2) / c.tau_step_ns2)) + 2
        n_tau = _fft_size(self.tau.size + 2 * reach)
        n_h = _fft_size(n_traces + 2 * int(half.max()) + 1)
        ops = np.zeros((2, self.candidates_m.size, n_tau, n_h))
        for i, (kap, hh) in enumerate(zip(kappa, half, strict=True)):
            h = np.arange(-hh, hh + 1)
            pos = kap * h.astype(float) ** 2 / c.tau_step_ns2  # tau offset in grid steps (>= 0)
            lo = np.floor(pos).astype(int)
            frac = pos - lo
            w = 1.0 / np.sqrt(h.size)  # noise-normalised: the stack of unit noise keeps unit variance
            # correlation along the parabola: stack(tau0, h0) = sum_h x(tau0 + kappa h^2, h0 + h); the
            # reference (index 1) stacks along the mirrored parabola, which no diffraction follows
            for j, sign in enumerate((-1, 1)):
                np.add.at(ops[j, i], ((sign * lo) % n_tau, (-h) % n_h), w * (1.0 - frac))
                np.add.at(ops[j, i], ((sign * (lo + 1)) % n_tau, (-h) % n_h), w * frac)
        spec = scipy.fft.rfft2(ops.astype(np.float32))
        self._ops[n_traces] = (spec, n_tau, n_h)
        return self._ops[n_traces]

    def curves(self, block: np.ndarray) -> np.ndarray:
        """The focus curves (2, n_candidates) of one block ``(R, N)``: the depth-weighted kurtosis of each
        candidate's stack over the block's apexes (row 0), and of the stack along the mirrored parabola
        (row 1, the reference).

        Noise, whatever its correlations and sparsity after the preprocessing, stacks alike along a
        parabola and its mirror image; a diffraction focuses only along its own."""
        img_spec, n = self._image_spectrum(block)
        return np.stack([self._kurtosis(img_spec, n, 0), self._kurtosis(img_spec, n, 1)])

    def _image_spectrum(self, block: np.ndarray) -> tuple[np.ndarray, int]:
        """The rfft2 of the block ``(R, N)`` resampled to squared time, at the operators' padded size; and N."""
        x = np.asarray(block)
        if x.ndim != 2 or x.shape[0] != self.rows:
            raise OdomInputError(f"block must be ({self.rows}, N), got {x.shape}")
        img = self._resample @ whiten(x)  # (T, N)
        _, n_tau, n_h = self._operators(x.shape[1])
        return scipy.fft.rfft2(img.astype(np.float32), s=(n_tau, n_h)), x.shape[1]

    def _kurtosis(self, img_spec: np.ndarray, n_traces: int, kind: int, which: slice = slice(None)) -> np.ndarray:
        """The depth-weighted kurtosis (C',) of the stacks of operator ``kind`` (0 focusing, 1 mirrored) for the
        candidates ``which``."""
        spec, n_tau, n_h = self._operators(n_traces)
        stacks = scipy.fft.irfft2(img_spec[None] * spec[kind][which], s=(n_tau, n_h))
        s2 = np.square(stacks[..., : self.tau.size, :n_traces])
        w = self._row_weight[None, :, None]
        m2 = np.sum(w * s2, axis=(-2, -1))
        m4 = np.sum(w * s2 * s2, axis=(-2, -1))
        return m4 / np.maximum(m2 * m2, 1e-30)

    def read(self, block: np.ndarray) -> FocusReading:
        """The reading of one block ``(R, N)``: the peak of the focusing curve; the confidence is its height
        over the reference curve's at the same candidate, less 1."""
        img_spec, n = self._image_spectrum(block)
        k = self._kurtosis(img_spec, n, 0)
        i = int(np.argmax(k))
        log_d = np.log(self.candidates_m)
        peak = log_d[i]
        if 0 < i < k.size - 1:
            a, b, c = k[i - 1], k[i], k[i + 1]
            den = a - 2.0 * b + c
            if den < 0:
                peak = log_d[i] + 0.5 * (a - c) / den * (log_d[1] - log_d[0])
        reference = float(self._kurtosis(img_spec, n, 1, slice(i, i + 1))[0])  # the mirrored stack, at the peak only
        conf = float(k[i] / max(reference, 1e-30) - 1.0)
        delta = float(np.exp(peak))
        return FocusReading(delta if conf >= self.cfg.confidence_floor else 0.0, delta, conf, k)

    def read_pair(self, prev: np.ndarray, curr: np.ndarray, step_traces: int) -> FocusReading:
        """The reading of a pair's block; its distance between the window stamps is ``step_traces * delta_m``."""
        return self.read(pair_block(prev, curr, step_traces))


def read_pairs(
    prev: np.ndarray, curr: np.ndarray, step_traces: int, cfg: FocusConfig | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Many pairs ``prev, curr (N, R, W)``: the distance between the window stamps ``step_traces * delta``
    (N,) [m] (0 where not read) and the confidence (N,)."""
    p, c = np.asarray(prev), np.asarray(curr)
    if p.shape != c.shape or p.ndim != 3:
        raise OdomInputError(f"prev {p.shape} and curr {c.shape} must be equal (N, R, W) stacks")
    reader = FocusReader(cfg, rows=p.shape[1])
    out = [reader.read_pair(a, b, step_traces) for a, b in zip(p, c, strict=True)]
    dist = np.array([step_traces * r.delta_m for r in out], dtype=np.float64)
    return dist, np.array([r.confidence for r in out], dtype=np.float64)


def _fft_size(n: int) -> int:
    """The smallest 2^a 3^b 5^c at least n (fast FFT lengths)."""
    best = 1 << int(np.ceil(np.log2(max(n, 1))))
    for m in range(n, best):
        r = m
        for p in (2, 3, 5):
            while r % p == 0:
                r //= p
        if r == 1:
            return m
    return best


def interp_matrix(x: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """The (Q, len(x)) matrix of linear interpolation from samples at ``x`` (ascending) to ``xq``."""
    j = np.clip(np.searchsorted(x, xq) - 1, 0, x.size - 2)
    f = np.clip((xq - x[j]) / (x[j + 1] - x[j]), 0.0, 1.0)
    m = np.zeros((xq.size, x.size))
    m[np.arange(xq.size), j] = 1.0 - f
    m[np.arange(xq.size), j + 1] = f
    return m
