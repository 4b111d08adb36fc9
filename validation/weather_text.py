"""The weather in words, for people: the wind (compass points, speeds, its height), the
turbulence by the low-altitude model's categories, gusts met or left out, and the warnings a
wind given without its turbulence figure or a gust after the flight's end call for."""

from __future__ import annotations

import math

# 16 compass points, clockwise from north
COMPASS = (
    "north", "north-northeast", "northeast", "east-northeast", "east", "east-southeast",
    "southeast", "south-southeast", "south", "south-southwest", "southwest", "west-southwest",
    "west", "west-northwest", "northwest", "north-northwest",
)  # fmt: skip

# The low-altitude turbulence flown (flightsim.turbulence) is set by W20, the mean wind at 20 ft
# above ground, alone: σ_w = 0.1·W20. The scene's Milspec severity 1–7 only turns it on (below
# 1000 ft, MIL-F-8785C §3.7 and MIL-HDBK-1797 give no severity: the probability-of-exceedance
# curves are the high-altitude model's). The words are the low-altitude model's: "light",
# "moderate" and "severe" turbulence are W20 = 15, 30 and 45 kt (7.72, 15.43 and 23.15 m/s; as in
# MathWorks' Aerospace Blockset "Dryden Wind Turbulence Model", after MIL-F-8785C).
KT = 1852.0 / 3600.0  # m/s
W20_CATEGORIES = (("light", 15 * KT), ("moderate", 30 * KT), ("severe", 45 * KT))
CATEGORY_WITHIN_MPS = 1 * KT  # a W20 within 1 kt of a category's is named by it


def turbulence_category(w20_mps: float) -> str:
    """The MIL-F-8785C low-altitude category of a wind at 20 ft: ``light``, ``moderate`` or
    ``severe`` within 1 kt of 15, 30 or 45 kt; else ``below light``, ``between light and
    moderate``, ``between moderate and severe`` or ``above severe``."""
    names = [n for n, w in W20_CATEGORIES]
    for name, w in W20_CATEGORIES:
        if abs(w20_mps - w) <= CATEGORY_WITHIN_MPS:
            return name
    above = [n for n, w in W20_CATEGORIES if w < w20_mps]
    if not above:
        return "below light"
    if len(above) == len(names):
        return "above severe"
    return f"between {above[-1]} and {names[len(above)]}"


def turbulence_figures(wind, height_agl_m: float | None = None) -> dict | None:
    """What the turbulence flown is, for report.json's ``wind.turbulence_flown`` (None without
    turbulence): its ``w20_mps``, ``sigma_w_mps`` (0.1·W20 at any height below 1000 ft), its
    ``category`` (:func:`turbulence_category`), and with ``height_agl_m`` (the flight's mean
    height above ground) ``sigma_uv_mps`` there, σ_u = σ_v."""
    if not wind.turbulence:
        return None
    from flightsim.turbulence import dryden_params

    w20 = float(wind.turbulence_wind_mps)
    known = height_agl_m is not None and math.isfinite(height_agl_m)
    su, _, sw, *_ = dryden_params(height_agl_m if known else 0.0, w20)  # σ_w: any height
    out = {"w20_mps": w20, "sigma_w_mps": float(sw), "category": turbulence_category(w20)}
    if known:
        out["height_agl_m"] = float(height_agl_m)
        out["sigma_uv_mps"] = float(su)
    return out


def mean_wind_at_20ft(wind) -> float:
    """The steady wind's horizontal speed at 20 ft above ground, by flightsim's profile."""
    from flightsim.turbulence import H20_M, wind_factor

    east, north, _ = wind.steady_mps
    return math.hypot(east, north) * wind_factor(H20_M)


def w20_warning(wind) -> str | None:
    """One line when the turbulence's W20 and the steady wind at 20 ft differ by more than a
    factor of 1.5 (MIL-F-8785C's W20 is the mean wind at 20 ft), or when a W20 is given without
    turbulence (severity 0 switches it off), else None."""
    if not wind.turbulence:
        w20 = float(wind.turbulence_wind_mps)
        if w20 <= 0.0:
            return None
        return (
            f"turbulence_wind {_n(w20)} m/s without turbulence: no turbulence is flown "
            "(turn it on with turbulence = 1 to 7 in [wind], or --wind turbulence=SEV,W20)"
        )
    w20, mean = float(wind.turbulence_wind_mps), mean_wind_at_20ft(wind)
    if max(w20, mean) <= 1.5 * min(w20, mean):
        return None
    air = (
        "in calm air" if round(mean, 1) == 0 else f"but the steady wind is {_n(mean)} m/s at 20 ft"
    )
    return (
        f"turbulence W20 {_n(w20)} m/s {air}: MIL-F-8785C's W20 is the mean wind at 20 ft "
        "(set it with turbulence_wind or --wind turbulence=SEV,W20)"
    )


def _sigmas(fig: dict) -> str:
    s = f"σ_w {_n(fig['sigma_w_mps'])} m/s"
    if "sigma_uv_mps" in fig:
        s += f", σ_u = σ_v {_n(fig['sigma_uv_mps'])} m/s at {fig['height_agl_m']:.0f} m"
    return s


def _turbulence_words(fig: dict) -> str:
    """``light turbulence`` or ``turbulence between light and moderate``."""
    c = fig["category"]
    return f"{c} turbulence" if c in dict(W20_CATEGORIES) else f"turbulence {c}"


def _n(v: float) -> str:
    """A speed or time for people: to 0.1, without trailing zeros."""
    return f"{round(v, 1) + 0.0:g}"


def compass_from(east: float, north: float) -> str:
    """The compass point a wind whose air moves along (east, north) blows from."""
    bearing = math.degrees(math.atan2(-east, -north)) % 360.0  # from, clockwise from north
    return COMPASS[math.floor(bearing / 22.5 + 0.5) % 16]


def _moving(east: float, north: float, up: float) -> str:
    """'from the west' for air moving east; 'upward'/'downward' for air moving mostly so."""
    if math.hypot(east, north) >= abs(up):
        return f"from the {compass_from(east, north)}"
    return "upward" if up > 0 else "downward"


def _gust(g) -> str:
    """``5 m/s from the southwest`` or, with a vertical part, ``5 m/s (4.6 m/s from the
    southwest, 1.9 m/s upward)``."""
    e, n, u = g.direction
    norm = math.sqrt(e * e + n * n + u * u)
    h, v = g.magnitude_mps * math.hypot(e, n) / norm, g.magnitude_mps * u / norm
    if round(h, 1) and round(v, 1):
        way = "upward" if v > 0 else "downward"
        return (
            f"{_n(g.magnitude_mps)} m/s ({_n(h)} m/s {_moving(e, n, 0.0)}, {_n(abs(v))} m/s {way})"
        )
    return f"{_n(g.magnitude_mps)} m/s {_moving(e, n, u)}"


def describe_wind(wind, height_agl_m: float | None = None, ended_s: float | None = None) -> str:
    """The weather in words: ``12 m/s from the west, moderate turbulence (W20 15.4 m/s at 20 ft,
    σ_w 1.5 m/s; Milspec 4 only turns it on), gust 6 m/s from the north at 60 s``, or ``calm``;
    with ``height_agl_m`` (the flight's mean height above ground) also σ_u = σ_v there.
    Directions are where the wind blows from (the meteorological convention), to 16 compass
    points. The turbulence is named by its W20 (:func:`turbulence_category`), not the severity.
    With ``ended_s`` (when the flight ended) each gust says whether the flight met it."""
    east, north, up = wind.steady_mps
    horizontal = math.hypot(east, north)
    parts = []
    if round(horizontal, 1):
        parts.append(f"{_n(horizontal)} m/s {_moving(east, north, 0.0)}")
    if round(up, 1):
        parts.append(f"{_n(abs(up))} m/s {'updraft' if up > 0 else 'downdraft'}")
    fig = turbulence_figures(wind, height_agl_m)
    if fig:
        parts.append(
            f"{_turbulence_words(fig)} (W20 {_n(fig['w20_mps'])} m/s at 20 ft, {_sigmas(fig)}; "
            f"Milspec {wind.turbulence} only turns it on)"
        )
    for g, met in zip(wind.gusts, gusts_met(wind, ended_s), strict=True):
        parts.append(
            f"gust {_gust(g)} at {_n(g.start_s)} s"
            + (
                ""
                if ended_s is None
                else " (met)"
                if met
                else f" (not met: the flight ended at {ended_s:.1f} s)"
            )
        )
    if not parts:
        return "calm"
    if not (round(horizontal, 1) or round(up, 1)):
        parts.insert(0, "no steady wind")
    return ", ".join(parts)


def gusts_met(wind, ended_s: float | None) -> list[bool]:
    """Whether the flight, which ended at ``ended_s`` (None: not flown), met each gust: the gust
    started before it ended."""
    return [ended_s is not None and g.start_s < ended_s for g in wind.gusts]


def late_gust_warning(wind, reference) -> str | None:
    """One line when a gust starts after the flown reference ends (the flight cannot meet it),
    else None; ``reference``: the timed reference (None: not flown)."""
    if reference is None or not len(reference.t):
        return None
    end = float(reference.t[-1])
    late = [f"{_n(g.start_s)} s" for g in wind.gusts if g.start_s >= end]
    if not late:
        return None
    return (
        f"warning: {len(late)} gust(s) start after the planned flight ends at {end:.1f} s "
        f"(at {', '.join(late)}): the flight does not meet them; give a start before {end:.0f} s"
    )


def weather_phrase(wind) -> str:
    """The weather as the end of a sentence: ``in a 30 m/s wind from the west``, ``in turbulence
    between light and moderate (W20 10 m/s at 20 ft, σ_w 1 m/s)``, ``in calm air``."""
    east, north, up = wind.steady_mps
    parts = []
    if round(math.hypot(east, north), 1):
        parts.append(f"a {_n(math.hypot(east, north))} m/s wind {_moving(east, north, 0.0)}")
    if round(up, 1):
        parts.append(f"a {_n(abs(up))} m/s {'updraft' if up > 0 else 'downdraft'}")
    fig = turbulence_figures(wind)
    if fig:
        parts.append(
            f"{_turbulence_words(fig)} (W20 {_n(fig['w20_mps'])} m/s at 20 ft, {_sigmas(fig)})"
        )
    for g in wind.gusts:
        parts.append(f"a gust of {_gust(g)} at {_n(g.start_s)} s")
    if not parts:
        return "in calm air"
    return "in " + (", ".join(parts[:-1]) + " and " if len(parts) > 1 else "") + parts[-1]
