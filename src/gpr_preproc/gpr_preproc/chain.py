"""The chain of steps, split where the along-track filters sit, and the look-ahead they cost.

Order (the paper's §III-B, after the CMU-GPR utilities), for raw counts ``(N, S)`` of one gap-free segment:

1. ``front_chain`` (per trace): counts → mV, dewow, Butterworth, FIR band-pass (forward and
   backward), all linear and applied as one cached matrix, then zero-time correction (per trace,
   or one shift per segment from the mean of its first ``zero_time_hold_traces`` traces);
2. background removal (optional, along the track): minus a centred moving mean over B traces.
   It comes after zero-time so that the airwave bands it removes are aligned;
3. ``back_chain`` (per trace): SEC gain, wavelet denoising;
4. Gaussian smoothing along the track (sigma in traces);
5. ``depth_chain`` (per trace): optional linear resampling of depth to R rows;
6. ``window_chain`` (per output window): with ``wavelet_mode: window`` the 2-D BayesShrink
   denoising instead of step 3's per-trace one.

Along-track steps (2, 4) are centred, so trace i is final only once trace i + r has arrived:
the look-ahead is ``r_background + r_gauss`` traces, with ``r_background = (B - 1) / 2`` when
background removal is on and ``r_gauss = int(truncate * sigma + 0.5)`` when the Gaussian is
on. Defaults (Gaussian sigma 1 trace, truncate 3, no background removal): 3 traces, 0.15 s at
20 traces/s; with background removal over B = 51 traces: 28 traces, 1.4 s at 20 traces/s.
At segment ends (the first and last trace of a segment: stream start, a gap, end of stream)
both the batch and the streaming implementation replicate the edge trace ("nearest").
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from gpr_preproc import filters
from gpr_preproc.config import PreprocConfig


def linear_front_steps(x_mv: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """Dewow, Butterworth and FIR band-pass, step by step. ``(..., S) -> (..., S)`` float64 mV."""
    x = np.asarray(x_mv, dtype=np.float64)
    if cfg.dewow_enabled:
        x = filters.dewow(x, degree=cfg.dewow_degree)
    if cfg.butter_enabled:
        sos = filters.butter_sos(
            cfg.butter_order, cfg.butter_kind, cfg.butter_low_mhz, cfg.butter_high_mhz, cfg.fs_hz
        )
        x = filters.butterworth(x, sos)
    if cfg.fir_enabled:
        taps = filters.fir_bandpass_taps(
            cfg.fir_taps, cfg.fir_low_mhz, cfg.fir_high_mhz, cfg.fs_hz, cfg.fir_window
        )
        x = filters.fir_forward_backward(x, taps)
    return x


@lru_cache(maxsize=8)
def linear_front_matrix(cfg: PreprocConfig) -> np.ndarray:
    """``(S, S)`` matrix of counts → mV → `linear_front_steps`: a trace ``c (S,)`` maps to ``c @ M``.

    Every one of these steps is linear and acts on a fixed-length trace with fixed padding
    rules (the Butterworth's odd extension and initial state included), so their composition
    is one matrix; built by passing unit impulses through the steps, it reproduces them to
    rounding and costs one matrix product per trace.
    """
    scale = cfg.full_scale_mv / filters.COUNTS_FULL_SCALE
    M = linear_front_steps(np.eye(cfg.n_samples) * scale, cfg)
    M.setflags(write=False)
    return M


def front_linear(counts: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """Counts → mV, dewow, Butterworth, FIR band-pass (as `linear_front_matrix`). ``(..., S) -> (..., S)``."""
    return np.asarray(counts, dtype=np.float64) @ linear_front_matrix(cfg)


def segment_shift(first: np.ndarray, cfg: PreprocConfig) -> int:
    """Segment-mode zero time: the shift [samples] of a segment, from its first traces ``(n, S)`` after
    `front_linear` (their mean trace's picked lobe goes to zero_time_sample)."""
    mean = np.asarray(first, dtype=np.float64)[: cfg.zero_time_hold_traces].mean(axis=0)
    return cfg.zero_time_sample - _pick(mean, cfg)


def _pick(trace: np.ndarray, cfg: PreprocConfig) -> int:
    kw = {"search_samples": cfg.airwave_search_samples, "threshold_frac": cfg.airwave_threshold_frac,
          "peak_samples": cfg.airwave_peak_samples}
    if cfg.zero_time_pick == "abs_peak":
        return int(filters.airwave_peak_sample(trace, **kw))
    return filters.first_lobe_sample(trace, polarity=-1 if cfg.zero_time_pick == "first_negative" else 1, **kw)


def zero_time(x: np.ndarray, cfg: PreprocConfig, *, shift: int | None = None) -> np.ndarray:
    """The zero-time step on `front_linear` output ``(..., S)``: with ``shift`` (segment mode) every trace
    moves by it; else each trace by its own pick."""
    if not cfg.zero_time_enabled:
        return x
    if shift is not None:
        return filters.shift_traces(x, np.full(x.shape[:-1], shift, dtype=np.int64))
    if cfg.zero_time_pick == "abs_peak":
        return filters.zero_time(x, target_sample=cfg.zero_time_sample, search_samples=cfg.airwave_search_samples,
                                 threshold_frac=cfg.airwave_threshold_frac, peak_samples=cfg.airwave_peak_samples)
    flat = np.asarray(x, dtype=np.float64).reshape(-1, x.shape[-1])
    shifts = np.array([cfg.zero_time_sample - _pick(t, cfg) for t in flat], dtype=np.int64)
    return filters.shift_traces(flat, shifts).reshape(x.shape)


def front_chain(counts: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """Per-trace steps before the along-track background removal, on one whole gap-free segment
    ``(N, S) -> (N, S)`` float64 (or one trace ``(S,)`` in trace mode): `front_linear`, then zero-time
    (segment mode: one `segment_shift` from the segment's first traces)."""
    x = front_linear(counts, cfg)
    if cfg.zero_time_enabled and cfg.zero_time_mode == "segment" and x.ndim == 2 and x.shape[0]:
        return zero_time(x, cfg, shift=segment_shift(x, cfg))
    return zero_time(x, cfg)


def back_chain(x: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """Per-trace steps between background removal and the Gaussian. ``(..., S) -> (..., S)``."""
    if cfg.sec_enabled:
        x = filters.sec_gain(x, a=cfg.sec_a, b=cfg.sec_b, threshold_sample=cfg.sec_threshold_sample)
    if cfg.wavelet_enabled and cfg.wavelet_mode == "trace":
        x = filters.wavelet_denoise(
            x, wavelet=cfg.wavelet_name, level=cfg.wavelet_level, threshold_scale=cfg.wavelet_threshold_scale
        )
    return x


def window_chain(window: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """Per-window steps, on each output window ``(R, W) -> (R, W)``: the 2-D wavelet denoising of
    ``wavelet_mode: window``, else the window unchanged."""
    if cfg.wavelet_enabled and cfg.wavelet_mode == "window":
        return filters.bayes_shrink_2d(window, wavelet=cfg.wavelet_2d_name, level=cfg.wavelet_2d_level)
    return window


def depth_chain(x: np.ndarray, cfg: PreprocConfig) -> np.ndarray:
    """Optional depth resampling. ``(..., S) -> (..., R)``."""
    return filters.resample_depth(x, cfg.resample_rows) if cfg.resample_rows else x


def background_weights(cfg: PreprocConfig) -> np.ndarray | None:
    """``(B,)`` weights of the background moving mean, or None when it is off."""
    return filters.moving_mean_weights(cfg.background_traces) if cfg.background_enabled else None


def gauss_weights(cfg: PreprocConfig) -> np.ndarray | None:
    """``(2r+1,)`` Gaussian weights along the track, or None when the Gaussian is off."""
    if not cfg.gauss_enabled:
        return None
    return filters.gaussian_weights(cfg.gauss_sigma_traces, truncate=cfg.gauss_truncate)


def _radius(weights: np.ndarray | None) -> int:
    return 0 if weights is None else (len(weights) - 1) // 2


def lookahead_traces(cfg: PreprocConfig) -> int:
    """Traces that must arrive after trace i before trace i is final (the along-track radii)."""
    return _radius(background_weights(cfg)) + _radius(gauss_weights(cfg))


def lookahead_s(cfg: PreprocConfig, *, trace_rate_hz: float | None = None) -> float:
    """`lookahead_traces` in seconds at `trace_rate_hz` (default: cfg.nominal_trace_rate_hz)."""
    rate = cfg.nominal_trace_rate_hz if trace_rate_hz is None else trace_rate_hz
    return lookahead_traces(cfg) / rate
