"""The ``[wind]`` table of a scene file (docs/design.md, "Scene files").

The steady wind and the gusts' directions are given in true axes, [east, north, up], whatever
the DEM's grid; the flight turns them into the local grid's axes (:func:`grid_from_true`) by the
grid convergence at the scene's origin (``psoba.gis.grid_convergence_deg``).
"""

from __future__ import annotations

import dataclasses
import math

from .errors import InputError, SceneError, is_whole
from .scene import Gust, Wind
from .terrain import Terrain

_ENU = ("east", "north", "up")
DEFAULT_TURBULENCE_WIND_MPS = 10.0  # W20 with turbulence and no turbulence_wind


def load_wind(r, file: str) -> Wind:
    """The scene's ``[wind]`` table (calm without one); ``r``: the scene file's reader
    (``psoba.scene_file._Reader``), ``file`` its name for messages."""
    wr = r.sub("wind")
    if wr is None:
        return Wind()
    gusts = []
    for gr in wr.subs("gusts"):
        gusts.append(
            Gust(
                start_s=gr.number("start"),
                rise_s=gr.number("rise", 1.0),
                hold_s=gr.number("hold", 2.0),
                magnitude_mps=gr.number("magnitude"),
                direction=gr.vector(
                    "direction", 3, (1.0, 0.0, 0.0), what="[east, north, up]", names=_ENU
                ),
            )
        )
        gr.done()
    sev = wr.get("turbulence", 0)
    if not (is_whole(sev) and 0 <= sev <= 7):
        raise wr.err(
            "turbulence",
            f"{sev!r} is not a Milspec severity",
            "give a whole number from 0 (none) to 7",
        )
    # The reader's own errors already name the file and the key; Wind's checks do not.
    steady = wr.vector("steady", 3, (0.0, 0.0, 0.0), what="[east, north, up] in m/s", names=_ENU)
    # W20 (m/s at 20 ft) sets the turbulence; the severity only turns it on. The default is not
    # the steady wind's at 20 ft (docs/design.md, "Frames and units": Turbulence): the summary warns when they differ.
    turbulence_wind = wr.number("turbulence_wind", DEFAULT_TURBULENCE_WIND_MPS if sev else 0.0)
    try:
        wind = Wind(
            steady_mps=steady,
            turbulence=sev,
            turbulence_wind_mps=turbulence_wind,
            gusts=tuple(gusts),
        )
    except InputError as exc:
        raise SceneError(f"{file}: wind: {exc}") from None
    wr.done()
    return wind


def grid_from_true(v, convergence_deg: float) -> tuple[float, float, float]:
    """A vector's local (x, y, z) components from its true (east, north, up) ones, on a grid
    whose +y axis lies ``convergence_deg`` clockwise from true north (the vector unchanged,
    as given, when it is 0)."""
    e, n, u = (float(c) for c in v)
    if convergence_deg == 0.0:
        return e, n, u
    g = math.radians(convergence_deg)
    c, s = math.cos(g), math.sin(g)
    return e * c - n * s, e * s + n * c, u


def wind_in_grid(wind: Wind, terrain: Terrain) -> Wind:
    """``wind`` (true axes) in the local grid's axes of ``terrain``: its steady wind and gust
    directions turned by the grid convergence at the origin (itself where that is 0)."""
    from .gis import grid_convergence_deg

    g = grid_convergence_deg(terrain)
    if g == 0.0:
        return wind
    gusts = tuple(
        dataclasses.replace(gu, direction=grid_from_true(gu.direction, g)) for gu in wind.gusts
    )
    return dataclasses.replace(wind, steady_mps=grid_from_true(wind.steady_mps, g), gusts=gusts)
