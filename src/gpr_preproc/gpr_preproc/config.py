"""The gpr_preproc configuration: the filter chain, the windows and pairs, gap handling.

Every filter step has a ``<step>_enabled`` switch. Time in the SEC gain is the sample index of
the zero-time-shifted trace (see `gpr_preproc.filters.sec_gain_curve`), as in the CMU-GPR
utilities, and the site presets ``a`` [1/sample], ``b`` [-] and ``thresh`` [sample] are theirs.
The presets mean the same gain at the same depth only with the utilities' origin as well
(``zero_time_pick: first_negative``, ``zero_time_sample: 0``: the mean trace's first negative
air-wave lobe at row 0). With the defaults (the first positive lobe at sample 10) that lobe sits
some samples after row 0, so a given depth gets the gain of a higher sample index, hence more
gain than the utilities give it (see docs/DESIGN.md, section 4.3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import pywt

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError

BUTTER_KINDS = ("bandpass", "lowpass", "highpass")
FIR_WINDOWS = ("triang", "hamming", "hann", "blackman", "boxcar")
ZERO_TIME_MODES = ("trace", "segment")
WAVELET_MODES = ("trace", "window")
ZERO_TIME_PICKS = ("abs_peak", "first_negative", "first_positive")
WAVELETS = ("haar", "db1", "db2", "db4", "db6", "sym4", "sym6", "sym8", "coif2")
SITES = ("gates_g", "nsh_b", "nsh_h")


@dataclass(frozen=True)
class PreprocConfig(Config):
    """Parameters of the preprocessing chain and of the B-scan windows and pairs."""

    component: ClassVar[str] = "gpr_preproc"

    #: SEC gain presets per CMU-GPR site: (a [1/sample], b [-], threshold [sample]).
    SEC_PRESETS: ClassVar[dict[str, tuple[float, float, int]]] = {
        "gates_g": (0.03, 0.7, 80),
        "nsh_b": (0.06, 0.5, 80),
        "nsh_h": (0.015, 0.0, 100),
    }

    # --- the trace ---
    n_samples: int = param(201, "samples per trace (fast-time length)", unit="samples", lo=16, hi=4096)
    sample_interval_ns: float = param(0.2, "fast-time sample interval (5 GHz)", unit="ns", lo=0.001, hi=100.0)
    full_scale_mv: float = param(
        50.0, "amplitude of a full-scale count (32767); mV = counts / 32767 * full_scale_mv", unit="mV",
        lo=1e-6, hi=1e6,
    )
    nominal_trace_rate_hz: float = param(
        20.0, "nominal trace rate, used only to state latencies in seconds", unit="Hz", lo=0.1, hi=10000.0
    )
    gap_threshold_s: float = param(
        0.25, "a stamp step above this starts a new segment (nothing is glued across it)", unit="s",
        lo=1e-6, hi=3600.0,
    )

    # --- along-track background removal (optional) ---
    background_enabled: bool = param(False, "subtract a centred moving mean trace (along the track)")
    background_traces: int = param(
        51, "traces in the centred moving mean (odd); look-ahead (B-1)/2", unit="traces", lo=3, hi=2001
    )

    # --- dewow ---
    dewow_enabled: bool = param(True, "subtract a least-squares polynomial over each trace")
    dewow_degree: int = param(3, "degree of the dewow polynomial", unit="-", lo=0, hi=8)

    # --- Butterworth ---
    butter_enabled: bool = param(True, "zero-phase Butterworth filter along fast time (sosfiltfilt)")
    butter_kind: str = param("bandpass", "Butterworth response", choices=BUTTER_KINDS)
    butter_order: int = param(4, "Butterworth order (per pass)", unit="-", lo=1, hi=10)
    butter_low_mhz: float = param(
        100.0, "Butterworth low cut-off (bandpass, highpass)", unit="MHz", lo=0.001, hi=1e6
    )
    butter_high_mhz: float = param(
        1200.0, "Butterworth high cut-off (bandpass, lowpass)", unit="MHz", lo=0.001, hi=1e6
    )

    # --- FIR band-pass ---
    fir_enabled: bool = param(True, "FIR band-pass along fast time, applied forward and backward")
    fir_taps: int = param(101, "FIR length (odd)", unit="taps", lo=3, hi=1001)
    fir_low_mhz: float = param(200.0, "FIR pass-band low edge", unit="MHz", lo=0.001, hi=1e6)
    fir_high_mhz: float = param(850.0, "FIR pass-band high edge", unit="MHz", lo=0.001, hi=1e6)
    fir_window: str = param("triang", "window of the FIR design (scipy.signal.firwin)", choices=FIR_WINDOWS)

    # --- zero-time ---
    zero_time_enabled: bool = param(
        True, "shift the traces so that their air wave's picked lobe lands on zero_time_sample"
    )
    zero_time_mode: str = param(
        "segment", "trace: each trace is shifted by its own pick; segment: one shift per gap-free segment, picked "
        "on the mean of its first zero_time_traces traces (the CMU-GPR utilities apply one shift to a sequence)",
        choices=ZERO_TIME_MODES,
    )
    zero_time_traces: int = param(
        20, "segment mode: a segment's first traces (at most window_traces, so that holding them delays no pair) "
        "whose mean trace is picked", unit="traces", lo=1, hi=4096,
    )
    zero_time_pick: str = param(
        "first_positive", "the lobe picked: abs_peak, the largest |x| after the first threshold crossing (it can jump "
        "between the air wave's and the ground wave's lobes); first_negative / first_positive, the first lobe of "
        "that sign (the CMU-GPR utilities put the first negative lobe at row 0)", choices=ZERO_TIME_PICKS,
    )
    zero_time_sample: int = param(10, "sample where the picked lobe is put", unit="sample", lo=0, hi=4095)
    airwave_search_samples: int = param(
        100, "the airwave is searched in the first this many samples", unit="samples", lo=2, hi=4096
    )
    airwave_threshold_frac: float = param(
        0.5, "first sample with |x| above this fraction of the search-range maximum starts the airwave",
        unit="-", lo=0.01, hi=1.0,
    )
    airwave_peak_samples: int = param(
        10, "the peak of |x| is taken within this many samples after that first sample", unit="samples",
        lo=1, hi=1000,
    )

    # --- SEC gain ---
    sec_enabled: bool = param(True, "spreading-and-exponential-compensation gain t^b * exp(a t)")
    sec_a: float = param(0.03, "SEC exponential rate a (t in samples)", unit="1/sample", lo=0.0, hi=1.0)
    sec_b: float = param(0.7, "SEC power b", unit="-", lo=0.0, hi=5.0)
    sec_threshold_sample: int = param(
        80, "SEC gain is held flat after this sample", unit="sample", lo=0, hi=4095
    )

    # --- wavelet denoising ---
    wavelet_enabled: bool = param(True, "wavelet soft-threshold denoising")
    wavelet_mode: str = param(
        "trace", "trace: each trace in 1-D with the universal threshold (wavelet_name, wavelet_level); window: "
        "each output window in 2-D with BayesShrink (wavelet_2d_name, wavelet_2d_level), as the CMU-GPR "
        "utilities denoise a B-scan, after the Gaussian", choices=WAVELET_MODES,
    )
    wavelet_2d_name: str = param("db1", "window mode: PyWavelets wavelet", choices=WAVELETS)
    wavelet_2d_level: int = param(3, "window mode: decomposition levels", unit="-", lo=1, hi=10)
    wavelet_name: str = param("db4", "PyWavelets wavelet", choices=WAVELETS)
    wavelet_level: int = param(3, "decomposition levels", unit="-", lo=1, hi=10)
    wavelet_threshold_scale: float = param(
        1.0, "multiplier on the universal threshold sigma*sqrt(2 ln n)", unit="-", lo=0.0, hi=10.0
    )

    # --- Gaussian along the track ---
    gauss_enabled: bool = param(True, "1-D Gaussian smoothing along the track (across traces)")
    gauss_sigma_traces: float = param(1.0, "Gaussian sigma along the track", unit="traces", lo=0.05, hi=50.0)
    gauss_truncate: float = param(
        3.0, "kernel radius in sigmas: radius = int(truncate*sigma + 0.5) traces", unit="sigma",
        lo=0.5, hi=10.0,
    )

    # --- windows and pairs ---
    window_traces: int = param(64, "traces per B-scan window (W)", unit="traces", lo=2, hi=4096)
    pair_step_traces: int = param(
        8, "a new pair every k traces; a pair is windows k traces apart (k)", unit="traces", lo=1, hi=4096
    )
    resample_rows: int = param(
        0, "rows (depth samples) of the output windows by linear interpolation; 0 keeps n_samples",
        unit="rows", lo=0, hi=4096,
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        nyquist_mhz = 500.0 / self.sample_interval_ns
        if self.background_traces % 2 == 0:
            self._fail("background_traces", f"{self.background_traces} must be odd (a centred mean)")
        if self.fir_taps % 2 == 0:
            self._fail("fir_taps", f"{self.fir_taps} must be odd (a band-pass needs a type-I FIR)")
        if not self.fir_low_mhz < self.fir_high_mhz < nyquist_mhz:
            self._fail("fir_high_mhz", f"need fir_low_mhz < fir_high_mhz < Nyquist {nyquist_mhz:g} MHz")
        if self.butter_kind == "bandpass" and not self.butter_low_mhz < self.butter_high_mhz:
            self._fail("butter_high_mhz", "a bandpass needs butter_low_mhz < butter_high_mhz")
        if self.butter_kind != "highpass" and self.butter_high_mhz >= nyquist_mhz:
            self._fail("butter_high_mhz", f"{self.butter_high_mhz} is not below Nyquist {nyquist_mhz:g} MHz")
        if self.butter_kind != "lowpass" and self.butter_low_mhz >= nyquist_mhz:
            self._fail("butter_low_mhz", f"{self.butter_low_mhz} is not below Nyquist {nyquist_mhz:g} MHz")
        for name in ("zero_time_sample", "sec_threshold_sample"):
            if getattr(self, name) >= self.n_samples:
                self._fail(name, f"{getattr(self, name)} is not below n_samples {self.n_samples}")
        if self.airwave_search_samples > self.n_samples:
            self._fail("airwave_search_samples", f"exceeds n_samples {self.n_samples}")
        max_level = pywt.dwt_max_level(self.n_samples, self.wavelet_name)
        if self.wavelet_level > max(max_level, 1):
            self._fail(
                "wavelet_level",
                f"{self.wavelet_level} exceeds {max_level}, the most {self.wavelet_name} allows "
                f"on {self.n_samples} samples",
            )
        if self.resample_rows == 1:
            self._fail("resample_rows", "must be 0 (off) or at least 2")
        if self.gap_threshold_s <= 1.0 / self.nominal_trace_rate_hz:
            self._fail(
                "gap_threshold_s",
                f"{self.gap_threshold_s} s is not above the nominal trace interval "
                f"{1.0 / self.nominal_trace_rate_hz:g} s (every step would be a gap)",
            )

    def _fail(self, name: str, problem: str) -> None:
        raise ConfigError(f"{self.component}.{name}: {problem}")

    @classmethod
    def for_site(cls, site: str, **overrides: Any) -> PreprocConfig:
        """The config with the SEC gain preset of a CMU-GPR site; `overrides` change other fields."""
        if site not in cls.SEC_PRESETS:
            raise ConfigError(f"{cls.component}: unknown site {site!r} (known: {', '.join(SITES)})")
        a, b, thresh = cls.SEC_PRESETS[site]
        values = {"sec_a": a, "sec_b": b, "sec_threshold_sample": thresh}
        values.update(overrides)
        return cls(**values)

    @property
    def fs_hz(self) -> float:
        """Fast-time sampling frequency [Hz] (5e9 for 0.2 ns)."""
        return 1e9 / self.sample_interval_ns

    @property
    def rows(self) -> int:
        """Rows R of every output window: resample_rows, or n_samples when resampling is off."""
        return self.resample_rows if self.resample_rows else self.n_samples

    @property
    def zero_time_hold_traces(self) -> int:
        """Segment-mode zero time: the first traces of a segment whose mean trace is picked."""
        return min(self.zero_time_traces, self.window_traces)

    @property
    def gap_threshold_ns(self) -> int:
        """gap_threshold_s in integer nanoseconds."""
        return int(round(self.gap_threshold_s * 1e9))

