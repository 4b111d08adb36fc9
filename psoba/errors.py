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


def require_numbers(obj, names, *, positive: bool = False, label: str = "") -> None:
    """Raise InputError unless every named field of ``obj`` is a finite number, > 0 if ``positive``
    else ≥ 0. Booleans are not numbers here."""
    import math

    for name in names:
        v = getattr(obj, name)
        ok = (
            not isinstance(v, bool)
            and isinstance(v, int | float)
            and math.isfinite(v)
            and (v > 0 if positive else v >= 0)
        )
        if not ok:
            what = f"{label} {name}" if label else f"{type(obj).__name__}.{name}"
            raise InputError(
                f"{what} = {v!r} must be a {'positive' if positive else 'finite'} number{'' if positive else ' ≥ 0'}"
            )
