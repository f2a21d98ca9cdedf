"""Polled subscriptions: the node takes their messages itself, in batches, when it chooses.

Each executor wake-up costs rclpy a fraction of a millisecond (docs/DESIGN.md, section 4.9). A subscription the
executor waits on wakes the node once per message (1000 IMU messages a second at 5x replay); a polled one is read by
a timer or at the moment its data is needed, every waiting message at once. A group can be *armed* for a while:
then the executor waits on its subscriptions as on any other, and the next message wakes the node at once (the
fusion node arms its IMU subscription just before the sample that completes a keyframe).
"""

from __future__ import annotations

from rclpy.callback_groups import CallbackGroup

#: messages taken per subscription per look: /clock and timers still get their turn
MAX_TAKE = 1000


class PolledGroup(CallbackGroup):
    """A callback group the executor neither waits on nor runs while `armed` is false (the default): the node
    takes its messages itself. While armed it is an ordinary group: the executor, which reads `can_execute` each
    time it builds its wait set, wakes on a message and runs the subscription's callback."""

    def __init__(self) -> None:
        super().__init__()
        self.armed = False

    def can_execute(self, entity: object) -> bool:
        return self.armed

    def beginning_execution(self, entity: object) -> bool:
        return self.armed

    def ending_execution(self, entity: object) -> None:
        pass


def take_waiting(sub, out: list, limit: int = MAX_TAKE) -> list:  # noqa: ANN001 - an rclpy Subscription
    """Append to `out` the messages waiting on `sub` (at most `limit`), as the executor would take them;
    returns `out`."""
    for _ in range(limit):
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            break
        out.append(taken[0])
    return out
