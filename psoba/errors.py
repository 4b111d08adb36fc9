"""Errors a user can act on.

Every error that bad input can cause is an :class:`InputError` (a ``ValueError``), whose message
is one line that names the problem and how to fix it. Commands print that line and exit 2.

Validators raise it: :func:`require_numbers` (named fields of an object, ≥ 0 or > 0),
:func:`require_in` (one number in an interval), :func:`require_int` (a whole number ≥ a minimum);
:func:`require_toml_integers` (a loaded TOML document's integers within TOML's 64-bit range).
"""

from __future__ import annotations

import math
from numbers import Integral, Real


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
    for name in names:
        v = getattr(obj, name)
        ok = (
            not isinstance(v, bool)
            and isinstance(v, int | float)
            and _finite(v)
            and (v > 0 if positive else v >= 0)
        )
        if not ok:
            what = f"{label} {name}" if label else f"{type(obj).__name__}.{name}"
            raise InputError(
                f"{what} = {shown(v)} must be a {'positive' if positive else 'finite'} number{'' if positive else ' ≥ 0'}"
            )


def _finite(value) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False


def shown(value, width: int = 40) -> str:
    """``repr(value)`` for a message, cut to ``width`` characters (a 400-digit integer)."""
    r = repr(value)
    return r if len(r) <= width else f"{r[: width - 1]}…"


def is_number(value) -> bool:
    """A finite real number (Python or NumPy) a float can hold, not a boolean."""
    return isinstance(value, Real) and not isinstance(value, bool) and _finite(value)


TOML_INT = 2**63  # TOML's integers are 64-bit signed (TOML v1.0.0, "Integer")


def toml_integer_out_of_range(data, where: str = "") -> str | None:
    """The key (dotted, ``[i]`` for an array's item) of the first integer of a loaded TOML
    document outside TOML's 64-bit range, which Python's ``tomllib`` accepts; else None."""
    if isinstance(data, dict):
        keys = (k if k.replace("_", "a").replace("-", "a").isalnum() else f'"{k}"' for k in data)
        items = (
            (f"{where}.{k}" if where else k, v) for k, v in zip(keys, data.values(), strict=True)
        )
    elif isinstance(data, list):
        items = ((f"{where}[{i}]", v) for i, v in enumerate(data))
    else:
        return None
    for key, v in items:
        if isinstance(v, int) and not isinstance(v, bool) and not -TOML_INT <= v < TOML_INT:
            return key
        if found := toml_integer_out_of_range(v, key):
            return found
    return None


def require_toml_integers(data, file: str, error=None) -> None:
    """Raise ``error`` (InputError by default) if the loaded TOML document ``data`` of ``file``
    holds an integer TOML's 64-bit range does not."""
    if key := toml_integer_out_of_range(data):
        raise (error or InputError)(
            f"{file}: {key} is an integer beyond TOML's 64-bit range; give a value in range"
        )


def is_whole(value) -> bool:
    """A whole number (Python or NumPy), not a boolean."""
    return isinstance(value, Integral) and not isinstance(value, bool)


def require_int(value, name: str, minimum: int, hint: str = "") -> None:
    """Raise InputError unless ``value`` is a whole number (Python or NumPy, not a boolean)
    ≥ ``minimum``. ``hint`` is added in brackets, e.g. ``"the paper uses 50"``."""
    if not isinstance(value, Integral) or isinstance(value, bool) or value < minimum:
        raise InputError(
            f"{name} = {shown(value)} must be a whole number ≥ {minimum}"
            + (f" ({hint})" if hint else "")
        )


def require_in(
    value,
    name: str,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    open_low: bool = False,
    open_high: bool = False,
    hint: str = "",
) -> None:
    """Raise InputError unless ``value`` is a finite number (not a boolean) in the interval from
    ``low`` to ``high``, each end closed unless ``open_low`` / ``open_high``; an infinite end
    is no bound. The message states the interval: ``w = -1 must be a number ≥ 0``,
    ``v_max = 2 must be a number in (0, 1]``."""
    ok = is_number(value) and (
        (value > low if open_low else value >= low)
        and (value < high if open_high else value <= high)
    )
    if ok:
        return
    if math.isinf(low) and math.isinf(high):
        where = "finite number"
    elif math.isinf(high):
        where = f"number {'>' if open_low else '≥'} {low:g}"
    elif math.isinf(low):
        where = f"number {'<' if open_high else '≤'} {high:g}"
    else:
        where = f"number in {'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
    raise InputError(f"{name} = {shown(value)} must be a {where}" + (f" ({hint})" if hint else ""))
