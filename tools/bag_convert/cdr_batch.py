"""Serialize many messages of one fixed-layout type to CDR at once, with numpy.

Sensor logs turn into long runs of messages whose layout never changes: the same frame id, the
same array lengths, only the numbers differ. For such a run the byte offset of every field is
the same in every message, so the whole run is one (N, size) byte array filled column by column,
far faster than building and serializing message objects one by one (see docs/DESIGN.md,
section 4.2).
`serialize_batch` is checked against rosbags' `serialize_cdr`, byte for byte, in the tests.

Layout rules (OMG CDR, little endian, as rosbags and rclpy write it): a 4-byte encapsulation
header; each primitive aligned to its size (at most 8) counted from the end of that header;
a string is a 4-aligned uint32 length (including the NUL), its bytes and the NUL; a sequence is
a 4-aligned uint32 count followed by its elements; a fixed array is just its elements.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from rosbags.typesys.store import Typestore

_PRIMITIVES = {
    "bool": "u1", "byte": "u1", "char": "u1", "uint8": "u1", "int8": "i1",
    "uint16": "<u2", "int16": "<i2", "uint32": "<u4", "int32": "<i4",
    "uint64": "<u8", "int64": "<i8", "float32": "<f4", "float64": "<f8",
}
_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR_LE


@dataclass(frozen=True)
class _Slot:
    path: str
    offset: int
    dtype: np.dtype
    count: int  # elements (1 for a scalar)
    scalar: bool


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


class _Layout:
    """Byte offsets of every field of one message type, for given strings and sequence lengths."""

    def __init__(self, store: Typestore, msgtype: str, strings: Mapping[str, str], values: Mapping[str, object]):
        self.store, self.strings, self.values = store, strings, values
        self.slots: list[_Slot] = []
        self.constants: list[tuple[int, bytes]] = []
        self.size = self._walk(msgtype, "", 0)

    def _walk(self, msgtype: str, prefix: str, offset: int) -> int:
        for name, (kind, arg) in self.store.fielddefs[msgtype][1]:
            offset = self._field(f"{prefix}{name}", kind.name, arg, offset)
        return offset

    def _field(self, path: str, kind: str, arg, offset: int) -> int:  # noqa: ANN001 - rosbags field tuple
        if kind == "NAME":
            return self._walk(arg, path + ".", offset)
        if kind == "BASE":
            base = arg[0]
            if base == "string":
                text = self.strings.get(path, "").encode() + b"\x00"
                offset = _align(offset, 4)
                self.constants.append((offset, len(text).to_bytes(4, "little") + text))
                return offset + 4 + len(text)
            return self._elements(path, base, 1, offset, scalar=True)
        (elem_kind, elem_arg), count = arg
        if elem_kind.name != "BASE" or elem_arg[0] == "string":
            raise TypeError(f"{path}: only arrays and sequences of numbers are supported")
        if kind == "SEQUENCE":
            count = np.shape(self.values[path])[-1] if path in self.values else 0
            offset = _align(offset, 4)
            self.constants.append((offset, count.to_bytes(4, "little")))
            offset += 4
        return self._elements(path, elem_arg[0], count, offset, scalar=False)

    def _elements(self, path: str, base: str, count: int, offset: int, *, scalar: bool) -> int:
        dtype = np.dtype(_PRIMITIVES[base])
        offset = _align(offset, min(dtype.itemsize, 8)) if count else offset
        self.slots.append(_Slot(path, offset, dtype, count, scalar))
        return offset + dtype.itemsize * count


def serialize_batch(
    store: Typestore,
    msgtype: str,
    n: int,
    values: Mapping[str, np.ndarray | float | int],
    *,
    strings: Mapping[str, str] | None = None,
) -> list[bytes]:
    """CDR bytes of `n` messages of `msgtype`.

    `values` maps field paths (``"header.stamp.sec"``, ``"linear_acceleration.x"``,
    ``"orientation_covariance"``, ``"samples"``) to a scalar (the same in every message), an
    array of shape (n,) for a scalar field, or (n, count) / (count,) for an array or sequence
    field (one (count,) row is the same in every message); a sequence's length is taken from its
    value. `strings` maps string fields to their
    (constant) text. Fields not given are zero / empty, as in a default-constructed message.
    """
    layout = _Layout(store, msgtype, dict(strings or {}), values)
    known = {slot.path: slot for slot in layout.slots}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise KeyError(f"{msgtype} has no numeric field(s) {', '.join(unknown)}")
    body = np.zeros((n, layout.size), dtype=np.uint8)
    for offset, raw in layout.constants:
        body[:, offset : offset + len(raw)] = np.frombuffer(raw, dtype=np.uint8)
    for path, value in values.items():
        slot = known[path]
        width = slot.dtype.itemsize * slot.count
        array = np.asarray(value, dtype=slot.dtype)
        if slot.scalar:
            array = array.reshape(-1, 1)
        column = np.ascontiguousarray(np.broadcast_to(array, (n, slot.count)))
        body[:, slot.offset : slot.offset + width] = column.view(np.uint8).reshape(n, width)
    size = len(_ENCAPSULATION) + layout.size
    blob = np.concatenate([np.tile(np.frombuffer(_ENCAPSULATION, np.uint8), (n, 1)), body], axis=1).tobytes()
    return [blob[i * size : (i + 1) * size] for i in range(n)]
