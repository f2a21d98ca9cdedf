"""Counters of received, dropped and malformed input, per topic and reason.

A node never dies on one bad message: it drops it, counts it here, and the counts go out on
/diagnostics. Pure Python, so cores and tests can use it without ROS.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class InputCounters:
    """Per-topic tallies. `dropped` holds every rejected message, keyed by (topic, reason)."""

    received: Counter[str] = field(default_factory=Counter)
    accepted: Counter[str] = field(default_factory=Counter)
    dropped: Counter[tuple[str, str]] = field(default_factory=Counter)
    published: Counter[str] = field(default_factory=Counter)

    def receive(self, topic: str) -> None:
        self.received[topic] += 1

    def accept(self, topic: str) -> None:
        self.accepted[topic] += 1

    def drop(self, topic: str, reason: str) -> None:
        self.dropped[(topic, reason)] += 1

    def publish(self, topic: str) -> None:
        self.published[topic] += 1

    def dropped_total(self, topic: str | None = None) -> int:
        return sum(n for (t, _), n in self.dropped.items() if topic is None or t == topic)

    def as_key_values(self) -> list[tuple[str, str]]:
        """Flat, sorted (key, value) pairs, as diagnostic_msgs/KeyValue wants them."""
        out: list[tuple[str, str]] = []
        for name, counter in (("received", self.received), ("accepted", self.accepted),
                              ("published", self.published)):
            out += [(f"{name} {topic}", str(n)) for topic, n in sorted(counter.items())]
        out += [(f"dropped {topic} ({reason})", str(n)) for (topic, reason), n in sorted(self.dropped.items())]
        return out
