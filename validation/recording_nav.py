"""The navigation part of the Rerun recording: what the controller flew on beside the truth.

For a flight on sensors (any profile but ``ideal``; ``docs/design.md``, "The Rerun recording"):
    flight/estimate                  static: the estimated track (the flown track, the truth,
                                     is ``flight/path``)
    flight/estimate/uncertainty      ``sim_time``: the estimated position and its 3σ ellipsoid
    navigation/<quantity>/<axis>/…   ``sim_time``: the estimation error (estimate − truth) and
                                     its ±3σ band: ``error``, ``plus_3sigma``, ``minus_3sigma``;
                                     quantities ``position`` (m), ``velocity`` (m/s) and
                                     ``attitude`` (deg: the rotation from the true to the
                                     estimated attitude, a rotation vector), each per ENU axis
                                     ``east``, ``north``, ``up``
    navigation/nees/…                ``sim_time``: the filter's NEES (``value``) and its 95 %
                                     chi-square bounds (``lower``, ``upper``)
A flight on ``ideal`` sensors has none of these: its estimate is the truth.
"""

from __future__ import annotations

import math

import numpy as np

AXES = ("east", "north", "up")
UNITS = {"position": "m", "velocity": "m/s", "attitude": "deg"}
# how far a thinned series may stray from every full-rate sample (validation.recording_rate)
TOLERANCE = {"position": 0.05, "velocity": 0.02, "attitude": 0.05, "nees": 1.0}  # m, m/s, deg, -
COLOURS = ((220, 60, 60), (60, 170, 60), (60, 100, 230))  # per axis; the band in a paler tint


def has_navigation(log) -> bool:
    """Whether the flight flew on a filter's estimate (on any sensors but ``ideal``)."""
    return log is not None and len(log.t) > 0 and log.sensors != "ideal"


def navigation_views():
    """The blueprint's time-series views of the estimation errors, one per quantity."""
    import rerun.blueprint as rrb

    return [
        rrb.TimeSeriesView(
            origin=f"/navigation/{q}", name=f"{q} estimation error and ±3σ ({UNITS[q]})"
        )
        for q in UNITS
    ] + [rrb.TimeSeriesView(origin="/navigation/nees", name="NEES and its 95 % bounds")]


def errors(log) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per quantity, the estimation error (estimate − truth) and the filter's 1σ, (K, 3) each,
    ENU, in the recording's units (the attitude's, the rotation vector from the true to the
    estimated attitude, in degrees)."""
    return {
        "position": (log.est_pos - log.pos, log.est_sigma_pos),
        "velocity": (log.est_vel - log.vel, log.est_sigma_vel),
        "attitude": (np.degrees(-log.attitude_error()), np.degrees(log.est_sigma_att)),
    }


def tolerance(quantity: str, sigma: np.ndarray) -> float:
    """How far a thinned error or band of ``quantity`` may stray: ``TOLERANCE``, or half the
    filter's median 1σ (all axes) when that is smaller (a precise filter's small errors)."""
    med = float(np.nanmedian(sigma)) if np.isfinite(sigma).any() else math.inf
    return min(TOLERANCE[quantity], 0.5 * med) if med > 0 else TOLERANCE[quantity]


def write_navigation(rec, log, size: float, full: np.ndarray | None = None) -> dict[str, int]:
    """Log the estimated track, its 3σ ellipsoid and the errors with their bands into ``rec``;
    ``size`` is the drawn vehicle's size (m), ``full`` the samples logged at full rate
    (``validation.recording_rate``; default none). Returns the rows logged per entity."""
    import rerun as rr

    from .recording_rate import ELLIPSOID_S, periodic, thin
    from .recording_series import send

    t = log.t
    full = np.zeros(len(t), bool) if full is None else full
    rows: dict[str, int] = {}
    step = max(1, len(t) // 3000)
    rec.log(
        "flight/estimate",
        rr.LineStrips3D([log.est_pos[::step]], colors=[(255, 150, 0)], labels=["estimate"]),
        static=True,
    )
    half = np.maximum(np.nan_to_num(3.0 * log.est_sigma_pos, nan=0.0), size / 10)
    rows["flight/estimate/uncertainty"] = send(
        rec, "flight/estimate/uncertainty", t, periodic(t, ELLIPSOID_S, full),
        archetype=rr.Ellipsoids3D, centers=log.est_pos, half_sizes=half,
    )  # fmt: skip
    # one set of samples for every error, band and the NEES: at each logged time the error and
    # its band are both there, and so are the largest errors the report gives (horizontal,
    # vertical, attitude: taken across axes)
    errs = errors(log)
    cols, tols = [], []
    for q, (err, sigma) in errs.items():
        cols += [err, 3.0 * sigma]
        tols += [tolerance(q, sigma)] * 6
    cols.append(log.nees[:, None])
    tols.append(TOLERANCE["nees"])
    keep = full.copy()
    pos, att = errs["position"][0], errs["attitude"][0]
    for worst in (np.hypot(pos[:, 0], pos[:, 1]), np.abs(pos[:, 2]), np.linalg.norm(att, axis=1)):
        if np.isfinite(worst).any():
            keep[int(np.nanargmax(worst))] = True
    idx = thin(t, np.hstack(cols), tols, keep)
    for q, (err, sigma) in errs.items():
        for i, axis in enumerate(AXES):
            r, g, b = COLOURS[i]
            pale = (int((r + 510) / 3), int((g + 510) / 3), int((b + 510) / 3))
            for part, label, values, colour in (
                ("error", "error", err[:, i], (r, g, b)),
                ("plus_3sigma", "+3σ", 3.0 * sigma[:, i], pale),
                ("minus_3sigma", "−3σ", -3.0 * sigma[:, i], pale),
            ):
                ent = f"navigation/{q}/{axis}/{part}"
                line = rr.SeriesLines(colors=[colour], names=[f"{axis} {label}"])
                rec.log(ent, line, static=True)
                rows[ent] = send(rec, ent, t, idx, scalars=values)
    nav = log.nav_summary()
    lo, hi = nav["nees_bounds"]
    ends = np.array([0, len(t) - 1]) if len(t) > 1 else np.array([0])
    for part, values, colour, at in (
        ("value", log.nees, (40, 40, 40), idx),
        ("lower", np.full(len(t), lo), (150, 150, 150), ends),
        ("upper", np.full(len(t), hi), (150, 150, 150), ends),
    ):
        ent = f"navigation/nees/{part}"
        rec.log(ent, rr.SeriesLines(colors=[colour], names=[f"NEES {part}"]), static=True)
        rows[ent] = send(rec, ent, t, at, scalars=values)
    return rows
