"""The preprocessing steps, each a pure function of an array and plain parameters.

Layout: a B-scan is ``(N, S)`` — N traces (slow time, along the track) by S samples (fast
time, depth). Fast-time steps act along the last axis and accept one trace ``(S,)`` as well;
along-track steps act along axis 0 of an ``(N, S)`` array. Every function returns a new
float64 array and leaves its input unchanged. Filter designs are cached per parameter set.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pywt
from scipy import ndimage, signal

COUNTS_FULL_SCALE = 32767


def counts_to_mv(counts: np.ndarray, *, full_scale_mv: float = 50.0) -> np.ndarray:
    """Raw counts ``(..., S)`` to millivolts: ``counts / 32767 * full_scale_mv`` (float64)."""
    return np.asarray(counts, dtype=np.float64) * (full_scale_mv / COUNTS_FULL_SCALE)


# ----------------------------------------------------------------------------- dewow


@lru_cache(maxsize=16)
def _dewow_residual_matrix(n_samples: int, degree: int) -> np.ndarray:
    """``(S, S)`` symmetric projector onto the complement of the degree-`degree` polynomials."""
    x = np.linspace(-1.0, 1.0, n_samples)  # scaled abscissa: a well-conditioned Vandermonde
    V = np.vander(x, degree + 1)
    Q, _ = np.linalg.qr(V)
    P = np.eye(n_samples) - Q @ Q.T
    P.setflags(write=False)
    return P


def dewow(traces: np.ndarray, *, degree: int = 3) -> np.ndarray:
    """Subtract the least-squares polynomial of `degree` in sample index from each trace.

    Shapes: ``(..., S) -> (..., S)``. Equivalent to ``x - polyval(polyfit(n, x, degree), n)``
    per trace, computed as one matrix product.
    """
    x = np.asarray(traces, dtype=np.float64)
    return x @ _dewow_residual_matrix(x.shape[-1], degree)


# ----------------------------------------------------------------------------- Butterworth


@lru_cache(maxsize=16)
def butter_sos(order: int, kind: str, low_mhz: float, high_mhz: float, fs_hz: float) -> np.ndarray:
    """Second-order sections ``(n_sections, 6)`` of a digital Butterworth design (one pass)."""
    if kind == "bandpass":
        cutoff: float | list[float] = [low_mhz * 1e6, high_mhz * 1e6]
    elif kind == "lowpass":
        cutoff = high_mhz * 1e6
    elif kind == "highpass":
        cutoff = low_mhz * 1e6
    else:
        raise ValueError(f"unknown Butterworth kind {kind!r}")
    return signal.butter(order, cutoff, btype=kind, fs=fs_hz, output="sos")  # writable: sosfilt needs it


def butterworth(traces: np.ndarray, sos: np.ndarray) -> np.ndarray:
    """Zero-phase Butterworth along fast time (``scipy.signal.sosfiltfilt``, odd padding).

    Shapes: ``(..., S) -> (..., S)``; response ``|H(f)|²`` of the design `sos`.
    """
    return signal.sosfiltfilt(sos, np.asarray(traces, dtype=np.float64), axis=-1)


# ----------------------------------------------------------------------------- FIR band-pass


@lru_cache(maxsize=16)
def fir_bandpass_taps(n_taps: int, low_mhz: float, high_mhz: float, fs_hz: float, window: str) -> np.ndarray:
    """``(n_taps,)`` linear-phase band-pass taps (``scipy.signal.firwin``, one pass)."""
    taps = signal.firwin(n_taps, [low_mhz * 1e6, high_mhz * 1e6], window=window, pass_zero=False, fs=fs_hz)
    taps.setflags(write=False)
    return taps


@lru_cache(maxsize=16)
def _forward_backward_kernel(taps_bytes: bytes) -> np.ndarray:
    taps = np.frombuffer(taps_bytes, dtype=np.float64)
    kernel = np.convolve(taps, taps[::-1])
    kernel.setflags(write=False)
    return kernel


def fir_forward_backward(traces: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Apply FIR `taps` forward and backward along fast time: zero phase, response ``|H(f)|²``.

    Shapes: ``(..., S) -> (..., S)``. Implemented as one centred convolution with
    ``taps ⋆ reversed(taps)`` over the zero-padded trace, which is exactly forward-then-backward
    filtering of the zero-padded trace without truncating in between.
    """
    kernel = _forward_backward_kernel(np.ascontiguousarray(taps, dtype=np.float64).tobytes())
    return ndimage.convolve1d(np.asarray(traces, dtype=np.float64), kernel, axis=-1, mode="constant")


# ----------------------------------------------------------------------------- zero-time


def airwave_peak_sample(
    traces: np.ndarray, *, search_samples: int = 100, threshold_frac: float = 0.5, peak_samples: int = 10
) -> np.ndarray:
    """Index of the first airwave peak of each trace, ``(..., S) -> (...)`` int64.

    The airwave starts at the first sample in ``[0, search_samples)`` where ``|x|`` reaches
    ``threshold_frac`` of that range's maximum; its peak is the maximum of ``|x|`` within
    ``peak_samples`` after that start. An all-zero trace gives 0.
    """
    env = np.abs(np.asarray(traces, dtype=np.float64)[..., :search_samples])
    level = threshold_frac * env.max(axis=-1, keepdims=True)
    start = np.argmax(env >= level, axis=-1)
    offsets = np.arange(peak_samples)
    idx = np.minimum(start[..., None] + offsets, env.shape[-1] - 1)
    local = np.take_along_axis(env, idx, axis=-1)
    return start + np.argmax(local, axis=-1)


def first_lobe_sample(
    trace: np.ndarray, *, polarity: int, search_samples: int = 100, threshold_frac: float = 0.5,
    peak_samples: int = 10,
) -> int:
    """Index of the first lobe of one sign in a trace ``(S,)``: the first sample in ``[0, search_samples)``
    where ``polarity * x`` reaches ``threshold_frac`` of ``max |x|`` there, then the extreme of
    ``polarity * x`` within ``peak_samples`` after it. An all-zero trace gives 0.

    Unlike the largest ``|x|`` (`airwave_peak_sample`), a signed pick cannot jump between two lobes of
    nearly equal size (the air wave's positive peak and the ground wave's negative one, a nanosecond
    apart).
    """
    x = polarity * np.asarray(trace, dtype=np.float64)[:search_samples]
    level = threshold_frac * float(np.max(np.abs(x))) if x.size else 0.0
    if level <= 0.0:
        return 0
    start = int(np.argmax(x >= level))
    return start + int(np.argmax(x[start : min(start + peak_samples, x.size)]))


def shift_traces(traces: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Move each trace later by ``shift`` samples (earlier if negative), zero-filling.

    Shapes: traces ``(..., S)``, shift ``(...)`` int -> ``(..., S)``; ``y[n] = x[n - shift]``.
    """
    x = np.asarray(traces, dtype=np.float64)
    n = np.arange(x.shape[-1])
    src = n - np.asarray(shift)[..., None]
    valid = (src >= 0) & (src < x.shape[-1])
    out = np.take_along_axis(x, np.clip(src, 0, x.shape[-1] - 1), axis=-1)
    return np.where(valid, out, 0.0)


def zero_time(
    traces: np.ndarray,
    *,
    target_sample: int = 10,
    search_samples: int = 100,
    threshold_frac: float = 0.5,
    peak_samples: int = 10,
) -> np.ndarray:
    """Shift each trace so its first airwave peak (`airwave_peak_sample`) lands on `target_sample`.

    Shapes: ``(..., S) -> (..., S)``; the length is kept, vacated samples are zero.
    """
    x = np.asarray(traces, dtype=np.float64)
    if x.ndim == 1:  # the streaming case: the same rule without the per-row index arithmetic
        env = np.abs(x[:search_samples])
        start = int(np.argmax(env >= threshold_frac * env.max()))
        peak = start + int(np.argmax(env[start : min(start + peak_samples, env.size)]))
        shift = target_sample - peak
        out = np.zeros_like(x)
        if shift >= 0:
            out[shift:] = x[: x.size - shift]
        else:
            out[: x.size + shift] = x[-shift:]
        return out
    peak = airwave_peak_sample(
        x, search_samples=search_samples, threshold_frac=threshold_frac, peak_samples=peak_samples
    )
    return shift_traces(x, target_sample - peak)


# ----------------------------------------------------------------------------- SEC gain


@lru_cache(maxsize=16)
def sec_gain_curve(n_samples: int, *, a: float, b: float, threshold_sample: int) -> np.ndarray:
    """``(S,)`` SEC gain ``g(t) = t**b * exp(a*t)`` with t = sample index n (0, 1, ...).

    Time is the sample index, as in the CMU-GPR utilities (a in 1/sample), counted from the
    first sample of the (zero-time corrected) trace, so what a sample index means in two-way time
    depends on the zero-time convention (see `gpr_preproc.config`); for n > threshold_sample the gain is held
    at g(threshold_sample). With b > 0 the gain of sample 0 is 0; with b = 0 it is 1.
    """
    t = np.minimum(np.arange(n_samples, dtype=np.float64), float(threshold_sample))
    g = np.power(t, b) * np.exp(a * t)
    g.setflags(write=False)
    return g


def sec_gain(traces: np.ndarray, *, a: float, b: float, threshold_sample: int) -> np.ndarray:
    """Multiply each trace by `sec_gain_curve`. Shapes: ``(..., S) -> (..., S)``."""
    x = np.asarray(traces, dtype=np.float64)
    return x * sec_gain_curve(x.shape[-1], a=a, b=b, threshold_sample=threshold_sample)


# ----------------------------------------------------------------------------- wavelet denoising


@lru_cache(maxsize=16)
def wavelet_matrices(n_samples: int, wavelet: str, level: int) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The linear maps of ``pywt.wavedec`` / ``pywt.waverec`` (symmetric extension) on S samples.

    Returns ``(analysis (S, C), synthesis (C, S), n_approx, n_finest)``: the row vector of all
    C coefficients of a trace ``x (S,)`` is ``x @ analysis`` (approximation first, then the
    details from coarsest to finest, as wavedec orders them), ``c @ synthesis`` is waverec cut
    to S samples; the first `n_approx` coefficients are the approximation, the last
    `n_finest` the finest detail level. Both transforms are linear, so these matrices, built
    by transforming unit vectors, reproduce PyWavelets to rounding.
    """
    coeffs = pywt.wavedec(np.eye(n_samples), wavelet, mode="symmetric", level=level, axis=-1)
    sizes = [c.shape[-1] for c in coeffs]
    analysis = np.concatenate(coeffs, axis=-1)
    unit = np.split(np.eye(analysis.shape[1]), np.cumsum(sizes)[:-1], axis=-1)
    synthesis = pywt.waverec(unit, wavelet, mode="symmetric", axis=-1)[:, :n_samples]
    for m in (analysis, synthesis):
        m.setflags(write=False)
    return analysis, synthesis, sizes[0], sizes[-1]


def bayes_shrink_2d(image: np.ndarray, *, wavelet: str = "db1", level: int = 3) -> np.ndarray:
    """2-D wavelet denoising of one B-scan image ``(R, W) -> (R, W)`` with BayesShrink, as the CMU-GPR
    utilities denoise a whole B-scan: ``pywt.wavedec2`` (symmetric extension), the noise
    ``sigma = median(|d|) / 0.6745`` of the finest diagonal details, then for every detail subband the
    soft threshold ``sigma^2 / sigma_x`` with ``sigma_x^2 = max(mean(c^2) - sigma^2, 0)`` (the whole
    subband's largest |c| where sigma_x is 0: nothing there is signal); the approximation is kept.
    """
    x = np.asarray(image, dtype=np.float64)
    coeffs = pywt.wavedec2(x, wavelet, mode="symmetric", level=level)
    sigma = float(np.median(np.abs(coeffs[-1][2]))) / 0.6745
    out = [coeffs[0]]
    for details in coeffs[1:]:
        shrunk = []
        for c in details:
            sigma_x = np.sqrt(max(float(np.mean(c * c)) - sigma * sigma, 0.0))
            t = sigma * sigma / sigma_x if sigma_x > 0 else float(np.max(np.abs(c)))
            shrunk.append(np.sign(c) * np.maximum(np.abs(c) - t, 0.0))
        out.append(tuple(shrunk))
    return pywt.waverec2(out, wavelet, mode="symmetric")[: x.shape[0], : x.shape[1]]


def wavelet_denoise(
    traces: np.ndarray, *, wavelet: str = "db4", level: int = 3, threshold_scale: float = 1.0
) -> np.ndarray:
    """Per-trace wavelet soft-threshold denoising with the universal threshold.

    Shapes: ``(..., S) -> (..., S)``. Per trace: ``pywt.wavedec`` (symmetric extension),
    noise ``sigma = median(|d1|) / 0.6745`` from the finest detail coefficients (MAD),
    ``lambda = threshold_scale * sigma * sqrt(2 ln S)`` (VisuShrink), soft thresholding of every
    detail level (the approximation is kept), ``pywt.waverec`` cut back to S samples. The two
    transforms are applied as their matrices (`wavelet_matrices`), which is much faster than
    calling PyWavelets per trace.
    """
    x = np.asarray(traces, dtype=np.float64)
    n = x.shape[-1]
    analysis, synthesis, n_approx, n_finest = wavelet_matrices(n, wavelet, level)
    c = x @ analysis
    sigma = np.median(np.abs(c[..., -n_finest:]), axis=-1, keepdims=True) / 0.6745
    lam = threshold_scale * sigma * np.sqrt(2.0 * np.log(n))
    d = c[..., n_approx:]
    c[..., n_approx:] = np.sign(d) * np.maximum(np.abs(d) - lam, 0.0)
    return c @ synthesis


# ----------------------------------------------------------------------------- along the track


def gaussian_weights(sigma_traces: float, *, truncate: float = 3.0) -> np.ndarray:
    """``(2r+1,)`` normalized Gaussian kernel, radius ``r = int(truncate*sigma + 0.5)`` traces."""
    radius = int(truncate * sigma_traces + 0.5)
    k = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-0.5 * (k / sigma_traces) ** 2)
    return w / w.sum()


def moving_mean_weights(n_traces: int) -> np.ndarray:
    """``(B,)`` weights of a centred moving mean over an odd number `n_traces` of traces."""
    if n_traces % 2 == 0:
        raise ValueError(f"a centred moving mean needs an odd length, got {n_traces}")
    return np.full(n_traces, 1.0 / n_traces)


def along_track(bscan: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Centred weighted sum across traces with edge replication at both segment ends.

    Shapes: bscan ``(N, S)``, weights ``(2r+1,)`` -> ``(N, S)``;
    ``y[i] = sum_j weights[j] * x[clip(i + j - r, 0, N - 1)]`` (scipy.ndimage mode "nearest").
    """
    return ndimage.correlate1d(np.asarray(bscan, dtype=np.float64), weights, axis=0, mode="nearest")


def gaussian_along_track(
    bscan: np.ndarray, *, sigma_traces: float = 1.0, truncate: float = 3.0
) -> np.ndarray:
    """1-D Gaussian smoothing across traces only (never along depth). ``(N, S) -> (N, S)``."""
    return along_track(bscan, gaussian_weights(sigma_traces, truncate=truncate))


def remove_background(bscan: np.ndarray, *, n_traces: int = 51) -> np.ndarray:
    """Subtract the centred moving mean trace over `n_traces` (odd) traces. ``(N, S) -> (N, S)``."""
    x = np.asarray(bscan, dtype=np.float64)
    return x - along_track(x, moving_mean_weights(n_traces))


# ----------------------------------------------------------------------------- depth resampling


@lru_cache(maxsize=16)
def depth_resample_matrix(n_samples: int, n_rows: int) -> np.ndarray:
    """``(R, S)`` linear-interpolation matrix from S samples to R rows spanning the same depth.

    Row r sits at sample position ``r * (S - 1) / (R - 1)``. No anti-alias filter: rows
    fewer than ~2 * S * f_max / fs alias the band above the new Nyquist frequency.
    """
    pos = np.linspace(0.0, n_samples - 1.0, n_rows)
    lo = np.minimum(np.floor(pos).astype(np.int64), n_samples - 2)
    frac = pos - lo
    M = np.zeros((n_rows, n_samples))
    M[np.arange(n_rows), lo] = 1.0 - frac
    M[np.arange(n_rows), lo + 1] += frac
    M.setflags(write=False)
    return M


def resample_depth(traces: np.ndarray, n_rows: int) -> np.ndarray:
    """Linear resampling of fast time to `n_rows` samples. Shapes: ``(..., S) -> (..., R)``."""
    x = np.asarray(traces, dtype=np.float64)
    return x @ depth_resample_matrix(x.shape[-1], n_rows).T
