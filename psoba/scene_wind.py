"""The ``[wind]`` table of a scene file (docs/design.md, "Scene files")."""

from __future__ import annotations

from .errors import InputError, SceneError, is_whole
from .scene import Gust, Wind

_ENU = ("east", "north", "up")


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
    turbulence_wind = wr.number("turbulence_wind", 10.0 if sev else 0.0)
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
