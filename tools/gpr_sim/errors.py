"""The exception family of gpr_sim: bad simulation requests and bad benchmark definitions."""

from gpr_common.errors import GprLocError


class SimError(GprLocError):
    """Root of gpr_sim's errors: a simulation request or one of its files is unusable."""


class BenchmarkError(SimError):
    """The benchmark definition file is malformed or breaks one of its documented rules."""


class TruthError(SimError):
    """A truth sidecar is missing or does not belong to its sequence."""
