"""Joining B-scan pairs with their gate decisions by pair index, in a bounded buffer.

Either side may arrive first. An entry waits until its partner comes; it is stale (dropped and
counted) once its index is more than ``capacity`` below the newest index seen on either side,
or when its side holds more than ``capacity`` entries (the oldest goes). An arrival that is
already stale, or whose index was matched or is already waiting, is refused the same way. An
index far below the newest (more than 4 x capacity: a restarted stream) clears the buffer.
Pure Python, no ROS.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Any

SIDES = ("pair", "decision")


@dataclass
class MatchEvents:
    """What one arrival caused: matched (pair, decision) items, evictions per side, refusals."""

    matched: list[tuple[Any, Any]] = field(default_factory=list)
    stale: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SIDES, 0))
    refused: str | None = None
    """Why the arriving item itself was not kept: "duplicate" or "stale"; None when kept or matched."""
    restarted: bool = False


class PairMatcher:
    """Pairs and decisions waiting for each other, keyed by pair index (see the module doc)."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._wait: dict[str, OrderedDict[int, Any]] = {s: OrderedDict() for s in SIDES}
        self._done: deque[int] = deque(maxlen=capacity)
        self._done_set: set[int] = set()
        self._newest: int | None = None

    def waiting(self, side: str) -> int:
        """Entries of one side waiting for their partner."""
        return len(self._wait[side])

    def clear(self) -> None:
        for w in self._wait.values():
            w.clear()
        self._done.clear()
        self._done_set.clear()
        self._newest = None

    def add(self, side: str, index: int, item: Any) -> MatchEvents:
        """One arrival on ``side`` ("pair" or "decision"); returns what it caused."""
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, got {side!r}")
        other = SIDES[1 - SIDES.index(side)]
        events = MatchEvents()
        index = int(index)
        if self._newest is not None and index < self._newest - 4 * self.capacity:
            self.clear()
            events.restarted = True
        if index in self._done_set or index in self._wait[side]:
            events.refused = "duplicate"
            return events
        if self._newest is not None and index < self._newest - self.capacity:
            events.refused = "stale"
            return events
        if index in self._wait[other]:
            partner = self._wait[other].pop(index)
            events.matched.append((item, partner) if side == "pair" else (partner, item))
            self._mark_done(index)
        else:
            self._wait[side][index] = item
        self._newest = index if self._newest is None else max(self._newest, index)
        self._evict(events)
        return events

    def _mark_done(self, index: int) -> None:
        if len(self._done) == self._done.maxlen:
            self._done_set.discard(self._done[0])
        self._done.append(index)
        self._done_set.add(index)

    def _evict(self, events: MatchEvents) -> None:
        limit = self._newest - self.capacity
        for s, wait in self._wait.items():
            for k in [k for k in wait if k < limit]:
                del wait[k]
                events.stale[s] += 1
            while len(wait) > self.capacity:
                del wait[min(wait)]
                events.stale[s] += 1
