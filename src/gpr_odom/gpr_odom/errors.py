"""The gpr_odom exception family: every error this package raises on purpose is an `OdomError`."""

from gpr_common.errors import GprLocError


class OdomError(GprLocError):
    """Root of the gpr_odom errors; the message is one line naming the file, field or input."""


class OdomInputError(OdomError, ValueError):
    """Arrays handed to the model or the estimator have the wrong shape, type or values."""


class WeightsError(OdomError):
    """A weights file or its manifest is missing, corrupt or does not match the model."""
