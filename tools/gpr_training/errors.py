"""The gpr_training exception family: every error this package raises on purpose is a `TrainingError`."""

from __future__ import annotations

from gpr_common.errors import GprLocError


class TrainingError(GprLocError):
    """Root of the gpr_training errors; the message is one line naming the file, field or input."""


class TrainingInputError(TrainingError, ValueError):
    """Arrays handed to a label rule or a metric have the wrong shape, type or values."""


class DatasetError(TrainingError):
    """A sequence folder cannot be turned into labelled pairs (no ground truth, too short, ...)."""


class LabelError(TrainingError):
    """Labels cannot be computed (no odometry predictions, no truth sidecar, too few pairs, ...)."""
