"""Errors a user can act on.

Every error that bad input can cause is an :class:`InputError` (a ``ValueError``), whose message
is one line that names the problem and how to fix it. Commands print that line and exit 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: a scene, a DEM, a parameter. The message is one line: problem; fix."""

    def __init__(self, message: str) -> None:
        # One line, always: a message is printed as it is by the command-line tools.
        super().__init__(" ".join(str(message).split()))


class SceneError(InputError):
    """A scene file that cannot be used as it is."""


class DemError(InputError):
    """A digital elevation model that cannot be read, or not as asked."""
