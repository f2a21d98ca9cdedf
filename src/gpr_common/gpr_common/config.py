"""Frozen-dataclass configs whose fields carry their meaning, unit and allowed range.

Every component has one config class::

    @dataclass(frozen=True)
    class PreprocConfig(Config):
        window_traces: int = param(64, "traces per B-scan window", unit="traces", lo=8, hi=1024)

The same field metadata drives validation (`Config.__post_init__`), the ROS parameter
descriptors of the node, the commented YAML files and the README parameter tables, so a
parameter is documented in exactly one place.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from gpr_common.errors import ConfigError

C = TypeVar("C", bound="Config")

_SCALARS = (bool, int, float, str)


@dataclass(frozen=True)
class ParamSpec:
    """What one config field means: the source for validation, ROS descriptors and docs."""

    name: str
    default: Any
    description: str
    unit: str
    lo: float | None
    hi: float | None
    choices: tuple[str, ...] | None

    @property
    def kind(self) -> type:
        """The scalar Python type of the value (element type for tuples)."""
        value = self.default[0] if isinstance(self.default, tuple) and self.default else self.default
        return type(value)

    def doc(self) -> str:
        """One line: meaning, unit, range and default, as shown in YAML comments and --help."""
        head = f"{self.description} [{self.unit}]" if self.unit else self.description
        parts = [head]
        if self.lo is not None or self.hi is not None:
            parts.append(f"range {_fmt(self.lo)}..{_fmt(self.hi)}")
        if self.choices:
            parts.append("one of " + "|".join(self.choices))
        parts.append(f"default {_fmt(self.default)}")
        return "; ".join(parts)


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def param(
    default: Any,
    description: str,
    *,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A config field with its documentation; `lo`/`hi` are inclusive bounds."""
    if isinstance(default, list):
        raise TypeError("use a tuple, not a list, as the default of a frozen config field")
    meta = {"description": description, "unit": unit, "lo": lo, "hi": hi, "choices": choices}
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class Config:
    """Base of every component config: validated on construction, built from mappings."""

    #: Name of the component, used in error messages ("gpr_preproc: window_traces ...").
    component: ClassVar[str] = "config"

    def __post_init__(self) -> None:
        for spec in self.specs():
            _check(self.component, spec, getattr(self, spec.name))

    @classmethod
    def specs(cls) -> list[ParamSpec]:
        """The documented fields of this config, in declaration order."""
        out = []
        for f in dataclasses.fields(cls):
            if "description" not in f.metadata:
                raise TypeError(f"{cls.__name__}.{f.name} is not declared with param()")
            out.append(
                ParamSpec(
                    name=f.name,
                    default=f.default,
                    description=f.metadata["description"],
                    unit=f.metadata["unit"],
                    lo=f.metadata["lo"],
                    hi=f.metadata["hi"],
                    choices=f.metadata["choices"],
                )
            )
        return out

    @classmethod
    def from_mapping(cls: type[C], values: Mapping[str, Any], *, source: str = "") -> C:
        """Build a config from plain values (YAML, ROS parameters); unknown keys are errors.

        Integers are accepted for float fields and lists for tuple fields. `source` (a file
        name, a node name) prefixes every error message.
        """
        where = f"{source}: " if source else ""
        specs = {s.name: s for s in cls.specs()}
        unknown = sorted(set(values) - set(specs))
        if unknown:
            raise ConfigError(
                f"{where}unknown parameter(s) {', '.join(unknown)} for {cls.component} "
                f"(known: {', '.join(specs)})"
            )
        kwargs = {}
        for name, raw in values.items():
            kwargs[name] = _coerce(f"{where}{cls.component}.{name}", specs[name], raw)
        try:
            return cls(**kwargs)
        except ConfigError as exc:
            raise ConfigError(f"{where}{exc}") from None

    @classmethod
    def from_items(cls: type[C], items: Sequence[str], *, option: str, **fields: Any) -> C:
        """The defaults with ``fields``, then the command-line ``FIELD=VALUE`` items (values read as YAML: true,
        0.001, [8, 16]) applied; ConfigError naming ``option`` (e.g. ``--set``) for a malformed item, an unknown
        field or a bad value."""
        import yaml

        values: dict[str, Any] = dict(fields)
        for item in items:
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise ConfigError(f"{option} {item!r}: expected FIELD=VALUE (a {cls.__name__} field)")
            try:
                values[key] = yaml.safe_load(value)
            except yaml.YAMLError:
                raise ConfigError(f"{option} {item!r}: the value is not YAML") from None
        return cls.from_mapping({**cls().to_mapping(), **values}, source=option)

    def to_mapping(self) -> dict[str, Any]:
        """Plain values, tuples as lists (YAML / ROS parameter friendly)."""
        return {
            s.name: list(getattr(self, s.name)) if isinstance(getattr(self, s.name), tuple) else getattr(self, s.name)
            for s in self.specs()
        }

    def replace(self: C, **changes: Any) -> C:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def _coerce(label: str, spec: ParamSpec, raw: Any) -> Any:
    default = spec.default
    if isinstance(default, tuple):
        if not isinstance(raw, (list, tuple)):
            raise ConfigError(f"{label}: expected a list, got {raw!r}")
        elem = spec.kind if default else None
        return tuple(_coerce_scalar(label, elem, v) if elem else v for v in raw)
    return _coerce_scalar(label, type(default), raw)


def _coerce_scalar(label: str, kind: type, raw: Any) -> Any:
    if kind is float and isinstance(raw, int) and not isinstance(raw, bool):
        return float(raw)
    if kind not in _SCALARS or type(raw) is not kind:
        raise ConfigError(f"{label}: expected {kind.__name__}, got {raw!r}")
    return raw


def _check(component: str, spec: ParamSpec, value: Any) -> None:
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            if spec.choices and v not in spec.choices:
                raise ConfigError(f"{component}.{spec.name}: {v!r} is not one of {', '.join(spec.choices)}")
            continue
        if v != v:  # NaN
            raise ConfigError(f"{component}.{spec.name}: NaN is not allowed")
        if spec.lo is not None and v < spec.lo:
            raise ConfigError(f"{component}.{spec.name}: {v} is below the minimum {spec.lo}")
        if spec.hi is not None and v > spec.hi:
            raise ConfigError(f"{component}.{spec.name}: {v} is above the maximum {spec.hi}")
