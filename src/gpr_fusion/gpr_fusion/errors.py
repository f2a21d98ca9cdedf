"""The gpr_fusion exception family.

The estimator never raises on a bad measurement (it drops and counts it); these errors are for
misuse of the API (wrong array shapes, wrong types) and for bad configuration.
"""

from gpr_common.errors import GprLocError


class FusionError(GprLocError):
    """Root of every error gpr_fusion raises on purpose."""


class FusionInputError(FusionError, ValueError):
    """An argument passed to the estimator has the wrong shape or type; the message names it."""
