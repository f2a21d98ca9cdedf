"""The root of the project's exception families.

Each package defines one family below `GprLocError` in its own `errors.py`; the command
line catches `GprLocError` and prints its message as one line, without a traceback.
"""


class GprLocError(Exception):
    """Base of every error gpr-loc raises on purpose (bad input, bad files, bad config)."""


class ConfigError(GprLocError, ValueError):
    """A configuration value or file is invalid; the message names the source and field."""


class MessageError(GprLocError, ValueError):
    """A ROS message's bytes cannot be read (truncated, not CDR); the message names the topic."""
