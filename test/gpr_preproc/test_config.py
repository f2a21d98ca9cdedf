"""PreprocConfig: defaults from the design, site presets, documented fields, rejected values."""

from __future__ import annotations

import pytest

from gpr_common.errors import ConfigError
from gpr_preproc.config import PreprocConfig


def test_defaults_follow_the_design():
    cfg = PreprocConfig()
    assert cfg.fs_hz == pytest.approx(5e9)
    assert (cfg.n_samples, cfg.dewow_degree) == (201, 3)
    assert (cfg.fir_taps, cfg.fir_low_mhz, cfg.fir_high_mhz, cfg.fir_window) == (101, 200.0, 850.0, "triang")
    assert cfg.gauss_sigma_traces == 1.0
    assert cfg.rows == 201 and cfg.replace(resample_rows=64).rows == 64
    assert cfg.gap_threshold_ns == 250_000_000


@pytest.mark.parametrize(
    ("site", "a", "b", "thresh"),
    [("gates_g", 0.03, 0.7, 80), ("nsh_b", 0.06, 0.5, 80), ("nsh_h", 0.015, 0.0, 100)],
)
def test_site_presets_set_the_sec_gain(site, a, b, thresh):
    cfg = PreprocConfig.for_site(site, window_traces=32)
    assert (cfg.sec_a, cfg.sec_b, cfg.sec_threshold_sample) == (a, b, thresh)
    assert cfg.window_traces == 32


def test_an_unknown_site_is_a_config_error_listing_the_known_ones():
    with pytest.raises(ConfigError, match="gates_g, nsh_b, nsh_h"):
        PreprocConfig.for_site("garage")


def test_every_step_has_a_switch_and_every_number_a_unit_and_a_range():
    specs = {s.name: s for s in PreprocConfig.specs()}
    for step in ("background", "dewow", "butter", "fir", "zero_time", "sec", "wavelet", "gauss"):
        assert specs[f"{step}_enabled"].kind is bool
    for spec in specs.values():
        assert spec.description
        if spec.kind in (int, float):
            assert spec.unit, spec.name
            assert spec.lo is not None and spec.hi is not None, spec.name
        if spec.kind is str:
            assert spec.choices and spec.default in spec.choices, spec.name


def test_a_mapping_round_trip_gives_the_same_config():
    cfg = PreprocConfig.for_site("nsh_b", resample_rows=128, background_enabled=True)
    assert PreprocConfig.from_mapping(cfg.to_mapping()) == cfg


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"background_traces": 50}, "background_traces: 50 must be odd"),
        ({"fir_taps": 100}, "fir_taps: 100 must be odd"),
        ({"fir_high_mhz": 2600.0}, "Nyquist 2500"),
        ({"fir_low_mhz": 900.0}, "fir_low_mhz < fir_high_mhz"),
        ({"butter_low_mhz": 1300.0}, "butter_low_mhz < butter_high_mhz"),
        ({"butter_kind": "lowpass", "butter_high_mhz": 2500.0}, "not below Nyquist"),
        ({"zero_time_sample": 201}, "zero_time_sample: 201 is not below n_samples"),
        ({"sec_threshold_sample": 300}, "sec_threshold_sample: 300"),
        ({"wavelet_level": 6}, "wavelet_level: 6 exceeds 4"),
        ({"resample_rows": 1}, "resample_rows"),
        ({"gap_threshold_s": 0.04}, "gap_threshold_s: 0.04 s is not above the nominal trace interval"),
        ({"butter_kind": "notch"}, "not one of bandpass"),
        ({"window_traces": 1}, "below the minimum"),
    ],
)
def test_inconsistent_values_are_rejected_naming_the_field(change, message):
    with pytest.raises(ConfigError, match=message):
        PreprocConfig(**change)


def test_a_highpass_butterworth_ignores_the_high_cut_off():
    cfg = PreprocConfig(butter_kind="highpass", butter_low_mhz=100.0, butter_high_mhz=5000.0)
    assert cfg.butter_kind == "highpass"
