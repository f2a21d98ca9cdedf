"""Bag playback without ROS: which messages, in which order, and when each is due.

The replayer node (`bag_convert.ros.replayer`) publishes what this yields. A message stamped
`t_ns` in the bag is due `(t_ns - t_first_ns) / rate` seconds after playback started, where
`t_first_ns` is the bag start plus `start_s`. With `loop`, playback starts over (the clock
jumps back) after the last message.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rosbags.highlevel import AnyReader

from bag_convert.errors import DataError


@dataclass(frozen=True)
class BagTopic:
    """A topic of a bag: name, ROS type (``pkg/msg/Name``) and message count."""

    name: str
    msgtype: str
    count: int


@dataclass(frozen=True)
class ReplayMessage:
    """A stored message: topic, bag time [ns], due time after playback start [s], CDR bytes."""

    topic: str
    t_ns: int
    due_s: float
    data: bytes


def open_bag(path: Path) -> AnyReader:
    """An opened reader; a missing or unreadable bag is one `DataError` line."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such bag")
    if path.suffix == ".bag":
        raise DataError(f"{path}: a '.bag' name is read as a ROS 1 bag; rename the rosbag2 folder")
    reader = AnyReader([path])
    try:
        reader.open()
    except Exception as exc:  # rosbags raises several unrelated types for broken bags
        lines = str(exc).strip().splitlines() or [type(exc).__name__]
        raise DataError(f"{path}: not a readable rosbag2 bag ({lines[0].rstrip(':')})") from None
    return reader


def bag_topics(reader: AnyReader) -> list[BagTopic]:
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    for conn in reader.connections:
        counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        types[conn.topic] = conn.msgtype
    return [BagTopic(name, types[name], counts[name]) for name in sorted(counts)]


def schedule(reader: AnyReader, *, rate: float = 1.0, start_s: float = 0.0,
             topics: set[str] | None = None) -> Iterator[ReplayMessage]:
    """The bag's messages in time order with their due times (one pass)."""
    if rate <= 0:
        raise DataError(f"rate {rate}: must be positive")
    t_first_ns = reader.start_time + int(round(start_s * 1e9))
    connections = [c for c in reader.connections if topics is None or c.topic in topics]
    for conn, t_ns, data in reader.messages(connections=connections, start=t_first_ns):
        yield ReplayMessage(conn.topic, t_ns, (t_ns - t_first_ns) * 1e-9 / rate, bytes(data))
