"""The warning lines of a GIS file's reading (``psoba.gis``): what it left out, and why."""

from __future__ import annotations

import sys


def warn_off_terrain(label: str, polys, off: dict, kept: int) -> None:
    """One line on standard error naming the features (or multipolygon parts) left out because
    they lie wholly off the terrain (``off``: feature index → (name, parts off)), and how many
    features and polygons were kept."""
    parts_of: dict[int, int] = {}
    for i, _ in polys:
        parts_of[i] = parts_of.get(i, 0) + 1
    whole = [name for i, (name, n) in off.items() if n == parts_of[i]]
    partly = [
        f"{name} ({n} of its {parts_of[i]} parts)"
        for i, (name, n) in off.items()
        if n < parts_of[i]
    ]
    left = ", ".join(whole + partly)
    print(
        f"warning: {label}: left out, wholly off the terrain: {left}; kept {len(parts_of) - len(whole)} "
        f"of its {len(parts_of)} polygon feature(s), as {kept} polygon(s)",
        file=sys.stderr,
    )


def warn_not_polygons(label: str, wkbs, polys) -> None:
    """One line on standard error for the features that hold no polygon (no geometry, an empty
    one, points or lines) and so were left out, by index; nothing when there are none."""
    have = {i for i, _ in polys}
    left = [i for i in range(len(wkbs)) if i not in have]
    if not left:
        return
    null = sum(wkbs[i] is None for i in left)
    shown = ", ".join(map(str, left[:8])) + (", …" if len(left) > 8 else "")
    print(
        f"warning: {label}: left out {len(left)} feature(s) holding no polygon (feature "
        f"{shown}: {null} with no geometry, {len(left) - null} empty, points or lines); kept "
        f"{len(have)} polygon feature(s)",
        file=sys.stderr,
    )
