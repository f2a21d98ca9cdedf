"""Checks of a message's header stamp at a node's input, before any core sees it.

A node drops a message whose stamp is unset (0: a default-constructed header) or far ahead of
the node's clock (ROS time: the wall clock, or /clock under use_sim_time), and, per stream, one
that repeats or goes behind the last accepted stamp. A stamp more than a jump limit behind the
last one is not dropped: the stream restarted (a bag loop, a restarted driver) and the node
starts over. One far-future stamp accepted would make every later good stamp look like a
jump back, which is why the future check comes first. Pure Python: no rclpy.
"""

from __future__ import annotations

UNSET = "stamp_unset"
FUTURE = "stamp_future"
DUPLICATE = "stamp_duplicate"
BACKWARDS = "stamp_backwards"
#: Not a drop reason: the stamp jumped back by more than the limit, the stream starts over.
JUMP_BACK = "jump_back"


def stamp_problem(t_ns: int, now_ns: int, *, max_future_ns: int) -> str | None:
    """None for a usable stamp, else the drop reason: `UNSET` for 0, `FUTURE` for a stamp more
    than `max_future_ns` after `now_ns` (not checked while `now_ns` is 0, i.e. sim time before
    the first /clock, or when `max_future_ns` is 0)."""
    if t_ns == 0:
        return UNSET
    if max_future_ns > 0 and now_ns > 0 and t_ns > now_ns + max_future_ns:
        return FUTURE
    return None


class StampOrder:
    """The last accepted stamp of one stream [int ns].

    `check(t_ns)` gives None (newer), `DUPLICATE`, `BACKWARDS` (older by at most `jump_back_ns`)
    or `JUMP_BACK` (older by more); it does not accept the stamp: `accept(t_ns)` does.
    """

    def __init__(self, *, jump_back_ns: int) -> None:
        self.jump_back_ns = int(jump_back_ns)
        self.last_ns: int | None = None

    def check(self, t_ns: int) -> str | None:
        if self.last_ns is None or t_ns > self.last_ns:
            return None
        if t_ns == self.last_ns:
            return DUPLICATE
        return JUMP_BACK if self.last_ns - t_ns > self.jump_back_ns else BACKWARDS

    def accept(self, t_ns: int) -> None:
        self.last_ns = int(t_ns)

    def clear(self) -> None:
        self.last_ns = None
