"""The dispersed flights in the recording (``validate --dispersions N``): every track, their
spread about the reference, and the worst flight in full.

    flight/dispersions/tracks             static LineStrips3D: each dispersed track (at most
                                          400 points), thin and faded: blue flyable, red not
    flight/dispersions/envelope           static LineStrips3D: the bounds of the flights'
                                          deviation from the reference at each station, and a
                                          cross-bar at each (see :func:`spread`)
    flight/dispersions/worst/path         static LineStrips3D: the worst flight's track,
                                          coloured by terrain clearance; it and the worst
                                          flight's series below thinned as the nominal's
                                          (``validation.recording_rate``)
    flight/dispersions/worst/vehicle      ``sim_time`` Transform3D (and a static body box)
    metrics/clearance/worst_dispersion    ``sim_time`` Scalars: the worst flight's clearance
    metrics/cross_track/worst_dispersion  ``sim_time`` Scalars: its cross-track error
    metrics/dispersion_spread/…           ``sim_time`` Scalars at the time the reference passes
                                          each station: ``lateral_low``, ``lateral_high``,
                                          ``vertical_low``, ``vertical_high`` (m)
    violations                            a text entry at 0: the probability and the worst flight

``recording.write_recording`` calls :func:`write_dispersions`, and its blueprint takes
:func:`dispersion_views`; both do nothing for a run without dispersions.
"""

from __future__ import annotations

import numpy as np

STATIONS = 200  # at most, and at least 1 m apart
TRACK_POINTS = 400
MIN_HORIZONTAL = 0.2  # |horizontal part| of the unit tangent below which a station is left out


def spread(ref, tracks: list[np.ndarray], stations: int = STATIONS) -> dict[str, np.ndarray]:
    """The dispersed tracks' deviation from the reference path, station by station.

    Every sample of every track is referred to the nearest vertex of the reference's curve
    (``ref.curve``, every 25 cm or finer): its offset less the part along the tangent T there is
    split into ``lateral`` (along the horizontal normal n = ẑ × T / |ẑ × T|, positive to the left)
    and ``vertical`` (along T × n, up for level flight). Samples are binned by the arc length of
    their vertex into stations at least 1 m apart; each station keeps the least and greatest of
    each. Stations where the path is near vertical (the horizontal part of T under 0.2: take-off
    and landing legs, where "lateral" means nothing) and stations no sample reached are NaN.
    A flight that strays further than the path's radius of turn could be referred to the wrong
    stretch of it; the flights here stay within metres of it.

    Returns ``s`` (station centres along the path, m), ``point`` (their points on the path),
    ``n`` and ``b`` (the two directions), ``lateral_low``/``lateral_high``,
    ``vertical_low``/``vertical_high`` (m)."""
    from scipy.spatial import cKDTree

    c, cs = ref.curve, ref.curve_s
    length = float(cs[-1])
    m = int(max(1, min(stations, np.floor(length))))
    tangent = np.gradient(c, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    horizontal = np.linalg.norm(tangent[:, :2], axis=1)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0], np.zeros(len(c))])
    normal /= np.maximum(horizontal, 1e-12)[:, None]
    binormal = np.cross(tangent, normal)
    edges = np.linspace(0.0, length, m + 1)
    lat = np.full((2, m), np.nan)
    ver = np.full((2, m), np.nan)
    tree = cKDTree(c)
    for pos in tracks:
        if len(pos) == 0:
            continue
        _, i = tree.query(pos)
        off = pos - c[i]
        off -= np.einsum("ij,ij->i", off, tangent[i])[:, None] * tangent[i]
        ok = horizontal[i] >= MIN_HORIZONTAL
        k = np.clip(np.searchsorted(edges, cs[i], side="right") - 1, 0, m - 1)[ok]
        for arr, v in (
            (lat, np.einsum("ij,ij->i", off, normal[i])[ok]),
            (ver, np.einsum("ij,ij->i", off, binormal[i])[ok]),
        ):
            lo = np.full(m, np.inf)
            hi = np.full(m, -np.inf)
            np.minimum.at(lo, k, v)
            np.maximum.at(hi, k, v)
            seen = np.isfinite(lo)
            arr[0, seen] = np.fmin(arr[0, seen], lo[seen])
            arr[1, seen] = np.fmax(arr[1, seen], hi[seen])
    centre = 0.5 * (edges[:-1] + edges[1:])
    j = np.clip(np.searchsorted(cs, centre), 0, len(c) - 1)
    steep = horizontal[j] < MIN_HORIZONTAL
    for arr in (lat, ver):
        arr[:, steep] = np.nan
    return {
        "s": centre,
        "point": c[j],
        "n": normal[j],
        "b": binormal[j],
        "lateral_low": lat[0],
        "lateral_high": lat[1],
        "vertical_low": ver[0],
        "vertical_high": ver[1],
    }


def _runs(points: np.ndarray) -> list[np.ndarray]:
    """The stretches of a (M, 3) polyline between NaN points, each of 2 points or more."""
    ok = np.isfinite(points).all(axis=1)
    out, start = [], None
    for i, good in enumerate([*ok, False]):
        if good and start is None:
            start = i
        elif not good and start is not None:
            if i - start >= 2:
                out.append(points[start:i])
            start = None
    return out


def dispersion_views(o) -> list:
    """The blueprint's view of the spread, for a run with dispersions."""
    if o.robustness is None or not o.robustness.tracks:
        return []
    import rerun.blueprint as rrb

    return [
        rrb.TimeSeriesView(
            origin="/metrics/dispersion_spread", name="dispersed flights' spread (m)"
        )
    ]


def write_dispersions(rec, o) -> None:
    """Log the dispersed flights of ``o`` (nothing for a run without them)."""
    r = o.robustness
    if r is None:
        return
    import rerun as rr

    from flightsim.trajectory import cross_track

    from .recording import _colours
    from .recording_rate import POSE_FLOOR_S, near, thin
    from .recording_series import TOLERANCE, quaternions, send

    sc, block = o.scene, r.block
    flyable = {f["index"]: f["flyable"] for f in block["flights"]}
    width = sc.terrain.width_m
    strips, colours = [], []
    for k, tr in sorted(r.tracks.items()):
        pos = tr["pos"]
        if len(pos) >= 2:
            strips.append(pos[:: max(1, len(pos) // TRACK_POINTS)])
            colours.append((70, 110, 220, 90) if flyable.get(k) else (230, 60, 60, 120))
    if strips:
        rec.log(
            "flight/dispersions/tracks",
            rr.LineStrips3D(strips, colors=colours, radii=[max(0.02, width / 8000)]),
            static=True,
        )
    ref = r.reference
    if ref is not None and strips:
        sp = spread(ref, [tr["pos"] for tr in r.tracks.values()])
        p, n, b = sp["point"], sp["n"], sp["b"]
        bounds = [
            p + sp["lateral_low"][:, None] * n,
            p + sp["lateral_high"][:, None] * n,
            p + sp["vertical_low"][:, None] * b,
            p + sp["vertical_high"][:, None] * b,
        ]
        lines = [run for edge in bounds for run in _runs(edge)]
        bars = [
            np.array([lo, hi])
            for a, z in ((bounds[0], bounds[1]), (bounds[2], bounds[3]))
            for lo, hi in zip(a, z, strict=True)
            if np.isfinite(lo).all() and np.isfinite(hi).all()
        ]
        if lines or bars:
            rec.log(
                "flight/dispersions/envelope",
                rr.LineStrips3D(lines + bars, colors=[(250, 170, 0, 200)]),
                static=True,
            )
        when = np.interp(sp["s"], ref.s, ref.t)
        ok = np.isfinite(sp["lateral_low"])
        if ok.any():
            times = [rr.TimeColumn("sim_time", duration=when[ok])]
            for key in ("lateral_low", "lateral_high", "vertical_low", "vertical_high"):
                rec.send_columns(
                    f"metrics/dispersion_spread/{key}",
                    indexes=times,
                    columns=rr.Scalars.columns(scalars=sp[key][ok]),
                )
    w = block["worst"]
    tr = r.tracks.get(w["index"])
    if tr is not None and len(tr["t"]) >= 2:
        t, pos, clear = tr["t"], tr["pos"], tr["clearance"]
        xt = cross_track(ref, pos) if ref is not None else None
        # thinned as the nominal flight is (validation.recording_rate), at full rate about its
        # closest approach, its largest cross-track error and its ends
        when = [t[0], t[-1], t[int(np.argmin(clear))]]
        when += [t[int(np.argmax(xt))]] if xt is not None else []
        full = near(t, when)
        d_min = sc.airspace.min_clearance_m
        quat = quaternions(tr["att"])
        tol = [TOLERANCE["position"]] * 3 + [TOLERANCE["quaternion"]] * 4
        idx = thin(t, np.column_stack([pos, quat]), tol, full)
        segs = np.stack([pos[idx][:-1], pos[idx][1:]], axis=1)
        rec.log(
            "flight/dispersions/worst/path",
            rr.LineStrips3D(
                segs, colors=_colours(clear[idx][:-1], 0.0, 2 * max(d_min, 1.0), "RdYlGn")
            ),
            static=True,
        )
        pose = thin(t, np.column_stack([pos, quat]), tol, full, POSE_FLOOR_S)  # drawn latest-at
        send(rec, "flight/dispersions/worst/vehicle", t, pose, archetype=rr.Transform3D,
             translation=pos, quaternion=quat)  # fmt: skip
        size = max(0.45, width / 400)
        rec.log(
            "flight/dispersions/worst/vehicle/body",
            rr.Boxes3D(half_sizes=[(size, size, size / 5)], colors=[(200, 40, 40)]),
            static=True,
        )
        idx = thin(t, clear, TOLERANCE["clearance"], full)
        send(rec, "metrics/clearance/worst_dispersion", t, idx, scalars=clear)
        if xt is not None:
            idx = thin(t, xt, TOLERANCE["cross_track"], full)
            send(rec, "metrics/cross_track/worst_dispersion", t, idx, scalars=xt)
    from .dispersions import worst_words

    lo, hi = block["ci95"]
    rec.set_time("sim_time", duration=0.0)
    rec.log(
        "violations",
        rr.TextLog(
            f"dispersions: {block['flyable']} of {block['n']} flyable, P = "
            f"{block['flyable_probability']:.3f} (95 % CI {lo:.3f}–{hi:.3f}); {worst_words(block)}",
            level=rr.TextLogLevel.INFO if block["flyable"] == block["n"] else rr.TextLogLevel.WARN,
        ),
    )
    rec.reset_time()
