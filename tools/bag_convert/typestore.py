"""The rosbags type store for gpr-loc bags: ROS 2 Jazzy types plus gpr_msgs from its .msg files."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from bag_convert.errors import DataError

GPR_MSGS = ("GprTrace", "BScanPair", "SaliencyDecision")


def msg_dir() -> Path:
    """Where the gpr_msgs .msg files are: the installed share/ folder, else the source tree."""
    candidates = (Path(sys.prefix) / "share" / "gpr_msgs" / "msg",
                  Path(__file__).resolve().parents[2] / "src" / "gpr_msgs" / "msg")
    for candidate in candidates:
        if all((candidate / f"{name}.msg").is_file() for name in GPR_MSGS):
            return candidate
    raise DataError(f"gpr_msgs .msg files not found in {' or '.join(str(c) for c in candidates)}")


@functools.cache
def gpr_typestore() -> Typestore:
    """Jazzy's types and gpr_msgs/msg/*, registered from the very .msg files the package builds."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in GPR_MSGS:
        types.update(get_types_from_msg((msg_dir() / f"{name}.msg").read_text(), f"gpr_msgs/msg/{name}"))
    store.register(types)
    return store
