"""Conversions at the message boundary: stamps to int nanoseconds, float arrays without copies."""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time

_NS = 1_000_000_000


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> int nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def ns_to_stamp(t_ns: int) -> Time:
    """int nanoseconds (>= 0) -> builtin_interfaces/Time."""
    sec, nanosec = divmod(int(t_ns), _NS)
    return Time(sec=sec, nanosec=nanosec)


def to_float32_field(values: np.ndarray) -> array.array:
    """A numpy array as the array('f') a float32[] field takes without per-element checks (~6 us)."""
    out = array.array("f")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float32).tobytes())
    return out


def to_int16_field(values: np.ndarray) -> array.array:
    """A numpy array as the array('h') an int16[] field takes without per-element checks."""
    out = array.array("h")
    out.frombytes(np.ascontiguousarray(values, dtype=np.int16).tobytes())
    return out


def from_float32_field(field: array.array | list[float]) -> np.ndarray:
    """A float32[] field as a read-only numpy view (copies only when rclpy handed a list)."""
    if isinstance(field, array.array):
        return np.frombuffer(field, dtype=np.float32)
    return np.asarray(field, dtype=np.float32)


def from_int16_field(field: array.array | list[int]) -> np.ndarray:
    """An int16[] field as a read-only numpy view (copies only when rclpy handed a list)."""
    if isinstance(field, array.array):
        return np.frombuffer(field, dtype=np.int16)
    return np.asarray(field, dtype=np.int16)
