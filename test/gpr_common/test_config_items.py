"""Config.from_items: command-line FIELD=VALUE items over a config's defaults, errors naming the option."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import pytest

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError


@dataclass(frozen=True)
class _Toy(Config):
    component: ClassVar[str] = "toy"

    rate_hz: float = param(10.0, "a rate", unit="Hz", lo=0.0, hi=100.0)
    on: bool = param(False, "a switch")
    sizes: tuple[int, ...] = param((1, 2), "some sizes")


def test_items_are_read_as_yaml_over_the_given_fields_over_the_defaults():
    cfg = _Toy.from_items(["on=true", "sizes=[3, 4, 5]"], option="--set", rate_hz=20.0)
    assert cfg == _Toy(rate_hz=20.0, on=True, sizes=(3, 4, 5))
    assert _Toy.from_items(["rate_hz=30"], option="--set", rate_hz=20.0).rate_hz == 30.0  # the item wins
    assert _Toy.from_items([], option="--set") == _Toy()


@pytest.mark.parametrize(("item", "message"), [
    ("rate_hz", "--model-set 'rate_hz': expected FIELD=VALUE (a _Toy field)"),
    ("=3", "--model-set '=3': expected FIELD=VALUE"),
    ("nope=1", "--model-set: unknown parameter(s) nope for toy"),
    ("rate_hz=500", "--model-set: toy.rate_hz"),
    ("sizes=[1, ", "--model-set 'sizes=[1, ': the value is not YAML"),
])
def test_a_bad_item_is_one_error_naming_the_option(item, message):
    with pytest.raises(ConfigError) as info:
        _Toy.from_items([item], option="--model-set")
    assert message in str(info.value)
