"""The Rerun recording of a run: scene, plan, flight, metrics and violations, with a blueprint.

Entity tree (``docs/design.md``, "The Rerun recording"):
    world/…                static: terrain mesh coloured by height, buildings (boxes and
                           footprint prisms, one solid mesh, names at their roofs), no-fly zones
                           (cylinders, cones and prisms), threats, start and goal;
                           world/violations/<id>: where checks failed
    plan/<algorithm>/…     static node path and smoothed curve; ``convergence`` on the
                           ``iteration`` timeline
    flight/…               ``sim_time`` timeline: vehicle pose, setpoint; static flown track
                           coloured by clearance, and the reference
    metrics/…              ``sim_time`` scalars with their limits: clearance, altitude above
                           ground, tilt, speed, ESC commands, cross-track error; the
                           limits are those the flight's checks applied (found by check id)
    navigation/…           on sensors: the estimation errors and their ±3σ bands, with the
                           estimated track under flight/ (validation.recording_nav)
    violations             text log entries at the time the failed checks happened, and
    events/<id>            the same as named moments (validation.recording_events)
    flight/dispersions/…   with --dispersions: every dispersed track, their spread about the
                           reference, the worst flight in full (validation.recording_dispersions)
One explicit ``RecordingStream``, whole series sent with ``send_columns`` at the rates of
``validation.recording_rate`` (full rate around every moment that matters, thinned within a
stated tolerance elsewhere; ``validation.recording_series`` writes them). The file is written
under a temporary name and renamed when complete.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .pipeline import Outcome
from .recording_attempts import write_attempts
from .recording_dispersions import dispersion_views, write_dispersions
from .recording_events import log_violations, violation_views
from .recording_nav import has_navigation, navigation_views
from .recording_series import write_series

APP_ID = "psoba-flight"
MAX_MESH_NODES = 250  # per side; larger terrains are decimated for the viewer


# matplotlib's "terrain" and "RdYlGn" colour maps as their anchors (position, r, g, b in 0..1),
# interpolated linearly as matplotlib does: the same colours without importing matplotlib
_RDYLGN = ((0.647, 0.0, 0.149), (0.843, 0.188, 0.153), (0.957, 0.427, 0.263), (0.992, 0.682, 0.38),
           (0.996, 0.878, 0.545), (1.0, 1.0, 0.749), (0.851, 0.937, 0.545), (0.651, 0.851, 0.416),
           (0.4, 0.741, 0.388), (0.102, 0.596, 0.314), (0.0, 0.408, 0.216))  # fmt: skip
COLOUR_MAPS = {
    "terrain": ((0.0, 0.2, 0.2, 0.6), (0.15, 0.0, 0.6, 1.0), (0.25, 0.0, 0.8, 0.4),
                (0.5, 1.0, 1.0, 0.6), (0.75, 0.5, 0.36, 0.33), (1.0, 1.0, 1.0, 1.0)),
    "RdYlGn": tuple((i / 10, *c) for i, c in enumerate(_RDYLGN)),
}  # fmt: skip


def _colours(values: np.ndarray, lo: float, hi: float, cmap: str) -> np.ndarray:
    v = np.clip((np.asarray(values, float) - lo) / max(hi - lo, 1e-9), 0.0, 1.0)
    anchors = np.array(COLOUR_MAPS[cmap])
    rgb = [np.interp(v, anchors[:, 0], anchors[:, 1 + k]) for k in range(3)]
    return (np.column_stack(rgb) * 255).astype(np.uint8)


def _terrain_mesh(terrain):
    ny, nx = terrain.shape
    sy = max(1, math.ceil(ny / MAX_MESH_NODES))
    sx = max(1, math.ceil(nx / MAX_MESH_NODES))
    h = terrain.heights_m[::sy, ::sx]
    my, mx = h.shape
    xs = terrain.x0_m + np.arange(0, nx, sx) * terrain.dx_m
    ys = terrain.y0_m + np.arange(0, ny, sy) * terrain.dy_m
    X, Y = np.meshgrid(xs, ys)
    verts = np.column_stack([X.ravel(), Y.ravel(), h.ravel()])
    idx = np.arange(my * mx).reshape(my, mx)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[:-1, 1:].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
    )
    tris = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    lo, hi = terrain.elevation_range_m
    return verts, tris, _colours(verts[:, 2], lo, hi, "terrain")


def _ring(cx, cy, r, z, n=48):
    a = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a), np.full(n, z)])


def _solid(rings, bottom: float, top: float):
    """Vertices and triangles of a vertical prism: a wall quad per edge and the roof."""
    import shapely

    verts, tris = [], []
    for r in rings:
        n = len(r)
        base = len(verts)
        verts += [(x, y, bottom) for x, y in r] + [(x, y, top) for x, y in r]
        for i in range(n):
            j = (i + 1) % n
            a, b, c, d = base + i, base + j, base + n + j, base + n + i
            tris += [(a, b, c), (a, c, d)]
    roof = shapely.constrained_delaunay_triangles(shapely.Polygon(rings[0], rings[1:]))
    for tri in roof.geoms:
        base = len(verts)
        verts += [(x, y, top) for x, y in list(tri.exterior.coords)[:3]]
        tris.append((base, base + 1, base + 2))
    return verts, tris


def _buildings(sc):
    """One mesh of every building (boxes and footprint prisms), and (roof point, name) of each."""
    verts, tris, names = [], [], []
    solids = []
    for b in sc.buildings:
        (cx, cy), (w, d, h) = b.center_m, b.size_m
        ring = [(cx - w / 2, cy - d / 2), (cx + w / 2, cy - d / 2), (cx + w / 2, cy + d / 2)]
        solids.append(([[*ring, (cx - w / 2, cy + d / 2)]], b.roof_m - h, b.roof_m, b.name))
    for pr in sc.building_prisms.prisms:
        ground = float(sc.terrain.height(pr.vertices).min())
        solids.append(([r.tolist() for r in pr.rings], ground, pr.top_m, pr.name))
    for rings, bottom, top, name in solids:
        v, t = _solid(rings, bottom, top)
        tris += [(a + len(verts), b + len(verts), c + len(verts)) for a, b, c in t]
        verts += v
        x, y = np.mean(rings[0], axis=0)
        names.append(((float(x), float(y), top), name or "building"))
    return np.array(verts), np.array(tris, dtype=np.uint32), names


def _no_fly_strips(sc, ceiling):
    """Rings (and a cone's generators) of each no-fly zone: cylinders and cones, then prisms."""
    lo, hi = sc.terrain.elevation_range_m
    shown_top = hi + (ceiling if math.isfinite(ceiling) else 100.0)
    out = []
    for z in sc.no_fly:
        top = z.top_m if math.isfinite(z.top_m) else shown_top
        cx, cy = z.center_m
        if z.shape == "cone":
            strips = [
                _ring(cx, cy, z.radius_m * (1 - f), z.base_m + f * (top - z.base_m))
                for f in (0.0, 0.25, 0.5, 0.75)
            ]
            strips += [
                np.array(
                    [
                        [cx + z.radius_m * math.cos(a), cy + z.radius_m * math.sin(a), z.base_m],
                        [cx, cy, top],
                    ]
                )
                for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)
            ]
        else:
            strips = [_ring(cx, cy, z.radius_m, zz) for zz in np.linspace(z.base_m, top, 5)]
        out.append((strips, z.name))
    for pr in sc.no_fly_prisms.prisms:
        floor = pr.floor_m if math.isfinite(pr.floor_m) else lo
        top = pr.top_m if math.isfinite(pr.top_m) else max(shown_top, floor + 10.0)
        strips = [
            np.column_stack([np.vstack([r, r[:1]]), np.full(len(r) + 1, zz)])
            for zz in np.linspace(floor, top, 5)
            for r in pr.rings
        ]
        out.append((strips, pr.name))
    return out


def write_recording(path: Path, o: Outcome) -> Path:
    """Write the recording of ``o`` to ``path`` (renamed into place when complete)."""
    import rerun as rr
    import rerun.blueprint as rrb

    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    sc, p, log = o.scene, o.plan, o.log
    rec = rr.RecordingStream(APP_ID, recording_id=f"{sc.name}-{o.algorithm}-{o.seed}")
    alg = o.algorithm
    # the limits the checks applied, by check id (the terrain clearance's away from the pads)
    limit = {c.id: c.extra.get("limit_away_m", c.limit) for c in o.checks}
    ceiling = limit.get("planned_ceiling", sc.airspace.ceiling_agl_m)
    metrics = rrb.Vertical(
        rrb.TimeSeriesView(origin="/metrics/clearance", name="terrain clearance (m)"),
        rrb.TimeSeriesView(origin="/metrics/altitude_agl", name="height above ground (m)"),
        rrb.TimeSeriesView(origin="/metrics/tilt", name="tilt (deg)"),
        rrb.TimeSeriesView(origin="/metrics/speed", name="speed (m/s)"),
        rrb.TimeSeriesView(origin="/metrics/cross_track", name="cross-track error (m)"),
        rrb.TimeSeriesView(origin="/metrics/esc", name="ESC commands"),
        *(  # one unit a plot: the watts would flatten the volts and the charge
            rrb.TimeSeriesView(origin=f"/metrics/battery/{key}", name=f"battery {what}")
            for key, what in (
                ("voltage_v", "voltage (V)"),
                ("current_a", "current (A)"),
                ("soc", "state of charge"),
            )
        ),
        *dispersion_views(o),
        rrb.TimeSeriesView(
            origin=f"/plan/{alg}/convergence",
            name="convergence (best fitness; on the iteration timeline)",
        ),
        name="flight",
    )
    nav = has_navigation(log)
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(
                    origin="/",
                    contents=["+ /world/**", "+ /plan/**", "+ /flight/**"],
                    name="scene and flight",
                ),
                violation_views(),
                row_shares=[4, 1],
            ),
            rrb.Tabs(metrics, rrb.Vertical(*navigation_views(), name="navigation"))
            if nav
            else metrics,
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="expanded"),
    )
    try:
        rec.save(tmp, default_blueprint=blueprint)
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        # ------------------------------------------------------------ world
        verts, tris, cols = _terrain_mesh(sc.terrain)
        rec.log(
            "world/terrain",
            rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, vertex_colors=cols),
            static=True,
        )
        if sc.buildings or len(sc.building_prisms):
            bv, bt, names = _buildings(sc)
            rec.log(
                "world/buildings",
                rr.Mesh3D(
                    vertex_positions=bv,
                    triangle_indices=bt,
                    vertex_colors=np.tile(np.array([180, 90, 60], dtype=np.uint8), (len(bv), 1)),
                ),
                static=True,
            )
            rec.log(
                "world/buildings/names",
                rr.Points3D(
                    [p for p, _ in names],
                    labels=[n for _, n in names],
                    colors=[(180, 90, 60)],
                    radii=[max(0.5, sc.terrain.width_m / 2000)],
                ),
                static=True,
            )
        for i, (strips, name) in enumerate(_no_fly_strips(sc, ceiling)):
            rec.log(
                f"world/no_fly/{i}",
                rr.LineStrips3D(strips, colors=[(220, 30, 30)], labels=[name or "no-fly zone"]),
                static=True,
            )
        if sc.threats:
            rec.log(
                "world/threats",
                rr.Ellipsoids3D(
                    centers=[t.center_m for t in sc.threats],
                    half_sizes=[(t.radius_m,) * 3 for t in sc.threats],
                    labels=[t.name or "threat" for t in sc.threats],
                    colors=[(255, 140, 0)],
                ),
                static=True,
            )
        m = sc.mission
        rec.log(
            "world/mission",
            rr.Points3D(
                [m.start_m, m.goal_m],
                labels=["start", "goal"],
                colors=[(0, 200, 0), (0, 90, 255)],
                radii=[max(1.0, sc.terrain.width_m / 500)],
            ),
            static=True,
        )
        # ------------------------------------------------------------ plan
        rec.log(
            f"plan/{alg}/nodes",
            rr.Points3D(
                p.nodes, colors=[(120, 120, 120)], radii=[max(0.3, sc.terrain.width_m / 1500)]
            ),
            static=True,
        )
        rec.log(
            f"plan/{alg}/node_path",
            rr.LineStrips3D([p.nodes], colors=[(150, 150, 150)]),
            static=True,
        )
        rec.log(
            f"plan/{alg}/curve",
            rr.LineStrips3D(
                [p.curve], colors=[(140, 0, 40)], radii=[max(0.1, sc.terrain.width_m / 3000)]
            ),
            static=True,
        )
        rec.send_columns(
            f"plan/{alg}/convergence",
            indexes=[rr.TimeColumn("iteration", sequence=np.arange(len(p.history)))],
            columns=rr.Scalars.columns(scalars=p.history),
        )
        # ------------------------------------------------------------ flight
        if log is not None and len(log.t):
            t = log.t
            clear = log.clearance
            step = max(1, len(t) // 3000)
            pts = log.pos[::step]
            if len(pts) > 1:
                segs = np.stack([pts[:-1], pts[1:]], axis=1)
                seg_clear = clear[::step][:-1]
                d_min = limit.get("planned_terrain_clearance", sc.airspace.min_clearance_m)
                rec.log(
                    "flight/path",
                    rr.LineStrips3D(
                        segs, colors=_colours(seg_clear, 0.0, 2 * max(d_min, 1.0), "RdYlGn")
                    ),
                    static=True,
                )
            rec.log(
                "flight/reference",
                rr.LineStrips3D(
                    [log.reference.curve[:: max(1, len(log.reference.curve) // 5000)]],
                    colors=[(90, 90, 255)],
                ),
                static=True,
            )
            write_series(rec, o, limit)  # flight/vehicle, setpoint, metrics, navigation
        log_violations(rec, o)  # markers, text entries, named moments (recording_events)
        write_dispersions(rec, o)  # flight/dispersions/…: every dispersed track, the worst
        write_attempts(rec, o)  # world/attempts/K/…: the earlier plans of a replanned run
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
