"""Configs validate on construction and build from mappings with errors that name the field."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, dataclass
from typing import ClassVar

import pytest

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError, GprLocError


@dataclass(frozen=True)
class ToyConfig(Config):
    component: ClassVar[str] = "toy"

    window_traces: int = param(64, "traces per window", unit="traces", lo=2, hi=1024)
    sigma_m: float = param(0.5, "position sigma", unit="m", lo=0.0)
    mode: str = param("hvs", "gate variant", choices=("hvs", "hv"))
    enabled: bool = param(True, "switch")
    taps: tuple[float, ...] = param((1.0, 2.0), "coefficients", lo=-10.0, hi=10.0)


def test_defaults_build_and_the_config_is_frozen():
    cfg = ToyConfig()
    assert cfg.window_traces == 64
    with pytest.raises(FrozenInstanceError):
        cfg.window_traces = 3  # type: ignore[misc]


def test_from_mapping_coerces_ints_to_floats_and_lists_to_tuples():
    cfg = ToyConfig.from_mapping({"sigma_m": 2, "taps": [3, 4.5]})
    assert cfg.sigma_m == 2.0 and isinstance(cfg.sigma_m, float)
    assert cfg.taps == (3.0, 4.5)
    assert ToyConfig.from_mapping(cfg.to_mapping()) == cfg


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"window_trace": 3}, "unknown parameter(s) window_trace for toy"),
        ({"window_traces": 1}, "toy.window_traces: 1 is below the minimum 2"),
        ({"window_traces": 2048}, "toy.window_traces: 2048 is above the maximum 1024"),
        ({"window_traces": 3.5}, "toy.window_traces: expected int"),
        ({"enabled": 1}, "toy.enabled: expected bool"),
        ({"mode": "vs"}, "toy.mode: 'vs' is not one of hvs, hv"),
        ({"sigma_m": float("nan")}, "toy.sigma_m: NaN is not allowed"),
        ({"taps": [1.0, 11.0]}, "toy.taps: 11.0 is above the maximum 10.0"),
        ({"taps": 1.0}, "toy.taps: expected a list"),
    ],
)
def test_a_bad_value_raises_a_config_error_naming_source_and_field(values, message):
    with pytest.raises(ConfigError) as info:
        ToyConfig.from_mapping(values, source="params.yaml")
    assert str(info.value).startswith("params.yaml: ")
    assert message in str(info.value)
    assert isinstance(info.value, GprLocError)


def test_doc_line_states_meaning_unit_range_and_default():
    specs = {s.name: s for s in ToyConfig.specs()}
    assert specs["window_traces"].doc() == "traces per window [traces]; range 2..1024; default 64"
    assert specs["mode"].doc() == "gate variant; one of hvs|hv; default hvs"
    assert specs["enabled"].doc() == "switch; default true"


def test_a_field_without_param_is_refused():
    @dataclass(frozen=True)
    class Undocumented(Config):
        x: int = 3

    with pytest.raises(TypeError, match="not declared with param"):
        Undocumented()
