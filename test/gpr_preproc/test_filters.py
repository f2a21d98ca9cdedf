"""Known answers for each preprocessing step of gpr_preproc.filters."""

from __future__ import annotations

import numpy as np
import pytest
import pywt
from scipy import signal

from gpr_preproc import filters
from gpr_preproc.config import PreprocConfig

FS_HZ = 5e9


def _sine_amplitude_phase(y: np.ndarray, f_hz: float, n: np.ndarray) -> tuple[float, float]:
    """Least-squares amplitude and phase of y ≈ A sin(2π f n / fs + φ)."""
    w = 2 * np.pi * f_hz / FS_HZ * n
    basis = np.stack([np.sin(w), np.cos(w)], axis=1)
    (s, c), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(s, c)), float(np.arctan2(c, s))


def test_counts_are_converted_to_millivolts_at_50_mv_full_scale():
    mv = filters.counts_to_mv(np.array([32767, -32767, 0, 16384], dtype=np.int16))
    np.testing.assert_allclose(mv, [50.0, -50.0, 0.0, 16384 / 32767 * 50.0])


def test_dewow_removes_a_cubic_trend():
    n = np.arange(201, dtype=np.float64)
    cubic = 2e-5 * (n - 60) ** 3 - 3e-3 * n**2 + 0.7 * n - 40.0
    np.testing.assert_allclose(filters.dewow(cubic, degree=3), 0.0, atol=1e-9 * np.abs(cubic).max())

    signal_500mhz = 5.0 * np.sin(2 * np.pi * 500e6 / FS_HZ * n)
    out = filters.dewow(cubic + signal_500mhz, degree=3)
    np.testing.assert_allclose(out, filters.dewow(signal_500mhz, degree=3), atol=1e-9)
    assert np.sqrt(np.mean((out - signal_500mhz) ** 2)) < 0.06 * 5.0  # the signal itself is kept


def test_dewow_equals_subtracting_numpy_polyfit():
    x = np.random.default_rng(1).normal(size=201) + np.linspace(0, 3, 201) ** 2
    n = np.arange(201)
    expected = x - np.polyval(np.polyfit(n, x, 3), n)
    np.testing.assert_allclose(filters.dewow(x, degree=3), expected, atol=1e-9)


@pytest.mark.parametrize("f_hz", [100e6, 500e6, 1.5e9])
def test_fir_band_pass_changes_a_sine_by_its_designed_response_squared(f_hz):
    taps = filters.fir_bandpass_taps(101, 200.0, 850.0, FS_HZ, "triang")
    _, h = signal.freqz(taps, worN=[f_hz], fs=FS_HZ)
    designed = float(np.abs(h[0]) ** 2)  # forward + backward
    n = np.arange(4001)
    x = np.sin(2 * np.pi * f_hz / FS_HZ * n + 0.3)
    y = filters.fir_forward_backward(x, taps)
    interior = slice(400, -400)  # away from the zero-padded ends (kernel radius 100 samples)
    amp, phase = _sine_amplitude_phase(y[interior], f_hz, n[interior])
    assert amp == pytest.approx(designed, rel=1e-3, abs=1e-7)
    if designed > 1e-3:
        assert phase == pytest.approx(0.3, abs=1e-3)  # zero phase


def test_fir_band_pass_passes_500_mhz_and_attenuates_100_mhz_and_1500_mhz():
    taps = filters.fir_bandpass_taps(101, 200.0, 850.0, FS_HZ, "triang")
    _, h = signal.freqz(taps, worN=[100e6, 500e6, 1.5e9], fs=FS_HZ)
    gain_db = 20 * np.log10(np.abs(h) ** 2)
    assert abs(gain_db[1]) < 0.1
    assert gain_db[0] < -20.0
    assert gain_db[2] < -40.0


def test_butterworth_changes_a_sine_by_its_designed_response_squared():
    sos = filters.butter_sos(4, "bandpass", 100.0, 1200.0, FS_HZ)
    n = np.arange(4001)
    for f_hz in (50e6, 500e6, 2e9):
        _, h = signal.sosfreqz(sos, worN=[f_hz], fs=FS_HZ)
        x = np.sin(2 * np.pi * f_hz / FS_HZ * n)
        amp, _ = _sine_amplitude_phase(filters.butterworth(x, sos)[800:-800], f_hz, n[800:-800])
        assert amp == pytest.approx(abs(h[0]) ** 2, rel=2e-3, abs=1e-6)


@pytest.mark.parametrize("site", ["gates_g", "nsh_b", "nsh_h"])
def test_sec_gain_matches_t_pow_b_exp_a_t_held_flat_after_the_threshold(site):
    a, b, thresh = PreprocConfig.SEC_PRESETS[site]
    x = np.ones((3, 201))
    out = filters.sec_gain(x, a=a, b=b, threshold_sample=thresh)
    n = np.arange(201, dtype=np.float64)
    expected = np.where(n <= thresh, n**b * np.exp(a * n), thresh**b * np.exp(a * thresh))
    np.testing.assert_allclose(out, np.broadcast_to(expected, (3, 201)), rtol=1e-12)
    assert out[0, 150] == out[0, thresh]


def _airwave_trace(peak_sample: int, n_samples: int = 201) -> np.ndarray:
    n = np.arange(n_samples)
    a = (np.pi * 500e6 * (n - peak_sample) / FS_HZ) ** 2
    ricker = (1 - 2 * a) * np.exp(-a)
    later = 0.3 * np.roll(ricker, 60)
    return ricker + later + np.random.default_rng(peak_sample).normal(0, 0.01, n_samples)


@pytest.mark.parametrize("target", [0, 10, 25])
def test_zero_time_puts_the_airwave_peak_at_the_configured_sample(target):
    peaks = [18, 30, 41, 55]
    traces = np.stack([_airwave_trace(p) for p in peaks])
    np.testing.assert_array_equal(filters.airwave_peak_sample(traces), peaks)
    out = filters.zero_time(traces, target_sample=target)
    np.testing.assert_array_equal(np.argmax(np.abs(out[:, :100]), axis=1), target)


def test_a_signed_pick_takes_the_first_lobe_of_its_sign_where_the_largest_one_would_jump():
    n = np.arange(201)
    air = np.exp(-(((n - 20) / 2.0) ** 2))  # the air wave's positive lobe at 20 ...
    for ground in (0.95, 1.05):  # ... and a negative ground-wave lobe 5 samples later, a little smaller or larger
        x = air - ground * np.exp(-(((n - 25) / 2.0) ** 2))
        assert filters.first_lobe_sample(x, polarity=1) == 20
        assert filters.first_lobe_sample(x, polarity=-1) == 25
    unsigned = [int(filters.airwave_peak_sample(air - g * np.roll(air, 5))) for g in (0.95, 1.05)]
    assert unsigned == [20, 25]  # the largest |x| jumps a lobe
    assert filters.first_lobe_sample(np.zeros(201), polarity=1) == 0


def test_zero_time_shifts_the_whole_trace_rigidly_and_zero_fills():
    x = _airwave_trace(40)
    out = filters.zero_time(x, target_sample=10)
    np.testing.assert_array_equal(out[:-30], x[30:])
    np.testing.assert_array_equal(out[-30:], 0.0)


def test_gaussian_acts_along_the_track_only():
    bscan = np.zeros((21, 50))
    bscan[10, 25] = 1.0
    out = filters.gaussian_along_track(bscan, sigma_traces=1.0, truncate=3.0)
    k = np.arange(-3, 4)
    w = np.exp(-0.5 * k**2)
    w /= w.sum()
    np.testing.assert_allclose(out[7:14, 25], w, rtol=1e-12)  # spread across traces ...
    out[7:14, 25] = 0.0
    np.testing.assert_array_equal(out, 0.0)  # ... and nowhere along depth


def test_along_track_filters_replicate_the_edge_trace_at_segment_ends():
    bscan = np.arange(5.0)[:, None] * np.ones((1, 3))
    out = filters.gaussian_along_track(bscan, sigma_traces=1.0, truncate=3.0)
    w = filters.gaussian_weights(1.0, truncate=3.0)
    padded = np.clip(np.arange(-3, 4), 0, 4).astype(float)  # trace 0 sees clip(i + j - r, 0, N-1)
    assert out[0, 0] == pytest.approx(float(w @ padded))


def test_background_removal_removes_a_flat_band_and_keeps_a_local_reflector():
    bscan = np.tile(np.sin(np.arange(201) / 5.0), (101, 1))
    bscan[50, 120] += 5.0
    out = filters.remove_background(bscan, n_traces=21)
    assert np.abs(np.delete(out, 120, axis=1)).max() < 1e-12
    assert out[50, 120] == pytest.approx(5.0 * (1 - 1 / 21))


def test_wavelet_denoising_keeps_only_the_approximation_band_of_white_noise():
    sigma = 0.5
    noise = np.random.default_rng(3).normal(0.0, sigma, (200, 201))
    out = filters.wavelet_denoise(noise, wavelet="db4", level=3)
    assert out.shape == (200, 201)
    # every detail coefficient of white noise lies below sigma*sqrt(2 ln n) but a few per mille,
    # so what is left is the level-3 approximation: 1/2**3 of the noise power
    assert np.sqrt(np.mean(out**2)) == pytest.approx(sigma / np.sqrt(2**3), rel=0.1)


def test_wavelet_denoising_reduces_noise_and_keeps_a_strong_500_mhz_wavelet():
    n = np.arange(201)
    a = (np.pi * 500e6 * (n - 100) / FS_HZ) ** 2
    clean = 10.0 * (1 - 2 * a) * np.exp(-a)
    noise = np.random.default_rng(3).normal(0.0, 0.5, (200, 201))
    out = filters.wavelet_denoise(clean + noise, wavelet="db4", level=3)
    assert np.sqrt(np.mean((out - clean) ** 2)) < 0.9 * np.sqrt(np.mean(noise**2))
    assert np.median(out[:, 100]) == pytest.approx(10.0, rel=0.25)  # soft thresholding shrinks it


def test_wavelet_denoising_with_threshold_scale_zero_is_the_identity():
    x = np.random.default_rng(4).normal(size=(4, 201))
    np.testing.assert_allclose(filters.wavelet_denoise(x, threshold_scale=0.0), x, atol=1e-10)


def test_depth_resampling_interpolates_linearly_and_keeps_both_ends():
    x = np.stack([np.linspace(3.0, 7.0, 201), np.arange(201.0) ** 1.0])
    out = filters.resample_depth(x, 64)
    np.testing.assert_allclose(out[0], np.linspace(3.0, 7.0, 64), atol=1e-12)
    np.testing.assert_allclose(out[1, [0, -1]], [0.0, 200.0])


def _fir_hann(x: np.ndarray) -> np.ndarray:
    return filters.fir_forward_backward(x, filters.fir_bandpass_taps(101, 200.0, 850.0, FS_HZ, "hann"))


FAST_TIME_STEPS = {
    "dewow": lambda x: filters.dewow(x),
    "butterworth": lambda x: filters.butterworth(x, filters.butter_sos(4, "bandpass", 100.0, 1200.0, FS_HZ)),
    "fir": lambda x: _fir_hann(x),
    "zero_time": lambda x: filters.zero_time(x),
    "sec_gain": lambda x: filters.sec_gain(x, a=0.03, b=0.7, threshold_sample=80),
    "wavelet": lambda x: filters.wavelet_denoise(x),
    "resample": lambda x: filters.resample_depth(x, 100),
}


@pytest.mark.parametrize("step", FAST_TIME_STEPS.values(), ids=FAST_TIME_STEPS.keys())
def test_each_fast_time_step_treats_one_trace_as_a_row_of_a_bscan(step):
    bscan = np.random.default_rng(5).normal(size=(6, 201)) + _airwave_trace(30)
    rows = np.stack([step(row) for row in bscan])
    np.testing.assert_allclose(step(bscan), rows, rtol=1e-9, atol=1e-9 * np.abs(rows).max())


def test_wavelet_denoising_equals_pywavelets_wavedec_soft_threshold_waverec():
    x = np.random.default_rng(6).normal(size=(5, 201)) * np.linspace(0.2, 3.0, 201)
    coeffs = pywt.wavedec(x, "db4", mode="symmetric", level=3, axis=-1)
    sigma = np.median(np.abs(coeffs[-1]), axis=-1, keepdims=True) / 0.6745
    lam = sigma * np.sqrt(2.0 * np.log(201))
    shrunk = [coeffs[0]] + [np.sign(d) * np.maximum(np.abs(d) - lam, 0.0) for d in coeffs[1:]]
    expected = pywt.waverec(shrunk, "db4", mode="symmetric", axis=-1)[:, :201]
    np.testing.assert_allclose(filters.wavelet_denoise(x, wavelet="db4", level=3), expected, atol=1e-12)


def test_the_2d_bayes_shrink_removes_noise_and_keeps_the_reflectors_of_a_generated_image():
    rows, cols = np.arange(201)[:, None], np.arange(64)[None, :]
    clean = np.zeros((201, 64))
    for apex_row, apex_col, width in ((40, 20, 6.0), (90, 45, 9.0), (140, 10, 12.0)):  # hyperbolas
        t = np.sqrt(apex_row**2 + ((cols - apex_col) * 60.0 / width) ** 2)
        a = (np.pi * 500e6 * (rows - t) / FS_HZ) ** 2
        clean += (1 - 2 * a) * np.exp(-a)
    noisy = clean + np.random.default_rng(3).normal(0.0, 0.2, clean.shape)
    out = filters.bayes_shrink_2d(noisy)
    assert out.shape == clean.shape
    assert np.sqrt(np.mean((out - clean) ** 2)) < 0.6 * np.sqrt(np.mean((noisy - clean) ** 2))
    def corr(x: np.ndarray) -> float:
        return float(np.corrcoef(x.ravel(), clean.ravel())[0, 1])

    assert corr(out) > corr(noisy) + 0.1  # measured 0.79 against 0.65: the echoes stand out of the noise
    # db1 (Haar) on a 500 MHz wavelet: measured, 62 % of the echoes' amplitude survives the shrinkage
    assert np.sum(out * clean) / np.sum(clean * clean) > 0.55
    np.testing.assert_allclose(filters.bayes_shrink_2d(clean * 0.0), 0.0)
