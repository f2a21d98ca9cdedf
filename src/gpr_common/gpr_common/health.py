"""Input health for /diagnostics, in the manner of robot_localization: what an operator can act on.

`InputHealth` watches a node's input topics through its `InputCounters`, sampled at every
diagnostics report, and grades the node:

- **WARN** while a watched topic's measured rate (messages received over the last ``window_s``) is
  under half its expected rate, or while any topic of the node had a message dropped within the last
  ``window_s``;
- **ERROR** while a watched topic has been silent (no message received) for longer than its
  timeout, or while the node reported an event that needs attention (a fusion reset) within the
  last ``window_s``;
- **OK** otherwise, and OK again as soon as the cause is older than the window.

Times are the node's clock in int nanoseconds (sim time in a replay, so a paused replay is not a
silence). Before the clock starts (0 ns under ``use_sim_time`` until ``/clock`` arrives) nothing is
graded; when the clock jumps back (a bag loop) the history starts again. The rate and the silence
are known to the resolution of the report period. Pure Python: no ROS.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

OK, WARN, ERROR = 0, 1, 2
"""The levels, as diagnostic_msgs/DiagnosticStatus has them."""
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}


@dataclass(frozen=True)
class Watch:
    """One watched input: its ``topic``, the rate it should arrive at (``expected_hz``, 0 = no rate check) and how
    long it may stay silent while the node runs (``timeout_s``, 0 = no silence check)."""

    topic: str
    expected_hz: float = 0.0
    timeout_s: float = 0.0


@dataclass(frozen=True)
class HealthReport:
    """The node's grade: ``level`` (OK, WARN, ERROR), a one-line ``message`` naming every cause (worst first) and
    the figures behind it, ``values`` ((key, value) strings: measured rate per watched topic)."""

    level: int
    message: str
    values: tuple[tuple[str, str], ...]


class InputHealth:
    """Grades a node's inputs from its counters (see the module docstring)."""

    def __init__(self, watches: Sequence[Watch], *, window_s: float = 5.0) -> None:
        if window_s <= 0:
            raise ValueError(f"window_s must be positive, got {window_s}")
        self.watches = tuple(watches)
        self.window_ns = int(round(window_s * 1e9))
        self._restart(None)

    def _restart(self, now_ns: int | None) -> None:
        self._start_ns = now_ns
        self._last_ns: int | None = now_ns
        self._samples: deque[tuple[int, dict[str, int], dict[str, int], int]] = deque()
        self._last_arrival_ns: dict[str, int] = {}
        self._last_events: int | None = None
        self._event_ns: int | None = None

    def update(self, now_ns: int, received: Mapping[str, int], dropped: Mapping[str, int], events: int = 0,
               event_name: str = "reset") -> HealthReport:
        """Sample the counters at ``now_ns``: ``received`` (watched topic -> total so far), ``dropped`` (any topic ->
        total so far) and ``events`` (a running count of events that need attention, named ``event_name``); the
        grade as of now."""
        if now_ns <= 0:
            return HealthReport(OK, "waiting for the clock", ())
        if self._last_ns is None or now_ns < self._last_ns:
            self._restart(now_ns)
        self._last_ns = now_ns
        recv = {w.topic: int(received.get(w.topic, 0)) for w in self.watches}
        drop = {topic: int(n) for topic, n in dropped.items()}  # every topic's drops count, watched or not
        if self._samples:
            _, prev_recv, _, _ = self._samples[-1]
            for topic, n in recv.items():
                if n > prev_recv[topic]:
                    self._last_arrival_ns[topic] = now_ns
        else:
            self._last_arrival_ns = {t: now_ns for t, n in recv.items() if n > 0}
        if self._last_events is not None and events > self._last_events:
            self._event_ns = now_ns
        self._last_events = events
        self._samples.append((now_ns, recv, drop, events))
        while len(self._samples) > 1 and self._samples[1][0] <= now_ns - self.window_ns:
            self._samples.popleft()
        return self._grade(now_ns, event_name)

    def _grade(self, now_ns: int, event_name: str) -> HealthReport:
        t0, recv0, drop0, _ = self._samples[0]
        _, recv1, drop1, _ = self._samples[-1]
        span_s = (now_ns - t0) * 1e-9
        window_s = self.window_ns * 1e-9
        errors: list[str] = []
        warnings: list[str] = []
        values: list[tuple[str, str]] = []
        for w in self.watches:
            rate = (recv1[w.topic] - recv0[w.topic]) / span_s if span_s > 0 else None
            values.append((f"rate {w.topic} [Hz]", "n/a" if rate is None else f"{rate:.1f}"))
            if w.expected_hz > 0:
                values.append((f"expected rate {w.topic} [Hz]", f"{w.expected_hz:g}"))
            silent_s = (now_ns - self._last_arrival_ns.get(w.topic, self._start_ns)) * 1e-9
            if w.timeout_s > 0 and silent_s > w.timeout_s:
                ever = w.topic in self._last_arrival_ns
                errors.append(f"{w.topic} silent for {silent_s:.1f} s" + ("" if ever else " (nothing received yet)"))
                continue
            # a full window is needed before a rate is judged (a topic that just started is not slow)
            if w.expected_hz > 0 and rate is not None and span_s >= 0.9 * window_s and rate < 0.5 * w.expected_hz:
                warnings.append(f"{w.topic} at {rate:.1f} Hz, expected {w.expected_hz:g} Hz")

        for topic in sorted(drop1):
            n_drop = drop1[topic] - drop0.get(topic, 0)
            if n_drop > 0:
                warnings.append(f"{topic}: {n_drop} dropped in the last {window_s:g} s")
        if self._event_ns is not None and now_ns - self._event_ns < self.window_ns:
            errors.append(f"{event_name} {(now_ns - self._event_ns) * 1e-9:.1f} s ago")
        level = ERROR if errors else WARN if warnings else OK
        return HealthReport(level, "; ".join(errors + warnings) or "ok", tuple(values))
