"""The gpr_preproc exception family: one root, one subclass for a malformed trace."""

from __future__ import annotations

from gpr_common.errors import GprLocError


class PreprocError(GprLocError):
    """Base of every error gpr_preproc raises on purpose (bad traces, bad arrays)."""


class MalformedTraceError(PreprocError, ValueError):
    """One trace cannot be used; `reason` is a short machine-readable tag for counting.

    Reasons: ``wrong_length``, ``wrong_shape``, ``wrong_type``, ``non_finite``,
    ``stamp_backwards`` (the stamp is earlier than, or equal to, the previous accepted one).
    """

    REASONS = ("wrong_length", "wrong_shape", "wrong_type", "non_finite", "stamp_backwards")

    def __init__(self, reason: str, message: str) -> None:
        if reason not in self.REASONS:
            raise ValueError(f"unknown malformed-trace reason {reason!r}")
        super().__init__(message)
        self.reason = reason
