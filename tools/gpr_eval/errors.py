"""The exception family of gpr_eval: sequences, models and results the evaluation cannot use."""

from gpr_common.errors import GprLocError


class EvalError(GprLocError):
    """Root of gpr_eval's errors; the message names the sequence, file or field and the problem."""


class SequenceError(EvalError):
    """A sequence folder cannot be evaluated (too short for a B-scan pair, no IMU, ...)."""


class ModelsError(EvalError):
    """The networks a mode needs are missing or do not fit the pairs."""


class TrajectoryError(EvalError):
    """A trajectory or ground-truth track is malformed (shapes, stamps) or too short to align."""


class ResultsError(EvalError):
    """A results file is unreadable or lacks what a report needs."""
