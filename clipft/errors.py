"""The user errors every layer raises: a message that says what is accepted, and no traceback.

The CLI turns these into one line on stderr and exit code 2; the library raises them before
anything is written, so a wrong value never leaves half a run behind.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value that cannot be used; the message says what is accepted."""


class ModelError(ValueError):
    """A model that cannot be created or loaded; the message says what would work."""


class TaskError(ValueError):
    """A task name or task definition that cannot be used."""


class FiducialError(RuntimeError):
    """Markers missing from an image, or a calibration that cannot be used."""
