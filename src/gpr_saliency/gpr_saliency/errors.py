"""The gpr_saliency exception family: every error this package raises on purpose is a `SaliencyError`."""

from __future__ import annotations

from gpr_common.errors import GprLocError


class SaliencyError(GprLocError):
    """Root of the gpr_saliency errors; the message is one line naming the file, field or input."""


class SaliencyInputError(SaliencyError, ValueError):
    """Arrays handed to the model or the gate have the wrong shape, type or values."""


class SaliencyWeightsError(SaliencyError):
    """A weights file or its manifest is missing, corrupt or does not match the model."""
