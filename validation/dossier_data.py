"""``flight.npz``: the compact series and map of a run, kept beside its report.

``validate`` writes it into every run folder (flown or not; ``docs/design.md``, "flight.npz").
The dossier draws its map and profiles from it and ``validate compare`` its joint recording, so
both can be made again from a run folder long after the run, without the scene's files or the
Rerun recording (which ``--no-recording`` leaves out). NumPy arrays only (read with
``allow_pickle=False``):

    format                  1
    run                     "<scene>-<algorithm>-<seed>": the run it is of
    terrain_x, terrain_y    (mx,), (my,) node positions, m; terrain_z (my, mx) heights, m
                            (decimated to at most MAX_NODES a side)
    crs, offset_m           the terrain's coordinate system and the local origin in it ("" if none)
    start, goal, takeoff, landing   (3,) absolute ENU, m
    plan_curve, plan_nodes  (N, 3), (n, 3); plan_ground (N,) the terrain under the curve
    shape_kind, shape_form, shape_name, shape_floor, shape_top   (S,) each building and no-fly
                            zone: "building" | "no_fly"; "box" | "prism" | "cylinder" | "cone";
                            floor and top, m (NaN: the ground / unbounded)
    ring_of (R,), ring_start (R + 1,), ring_xy (P, 2)   the outlines: ring r of shape ring_of[r]
                            is ring_xy[ring_start[r]:ring_start[r + 1]]
    threat_center (T, 3), threat_radius (T,), threat_name (T,)
    flown                   bool: the series below are there
    t (K,) s at SERIES_HZ; pos, pos_sp, vel, wind (K, 3); terrain, clearance (the centre's
    height above ground), tilt_deg, speed, cross_track, battery_soc, battery_v, battery_a (K,)
    ref_curve (M, 3)        the path flown (with the take-off and landing legs)
    est_pos, est_sigma_pos (K, 3)   the navigation estimate and its 1-sigma, when the log has them
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FLIGHT_FILE = "flight.npz"
FORMAT = 1
SERIES_HZ = 10.0
MAX_NODES = 300  # terrain nodes a side
SERIES = (
    "t", "pos", "pos_sp", "vel", "wind", "terrain", "clearance", "tilt_deg", "speed",
    "cross_track", "battery_soc", "battery_v", "battery_a",
)  # fmt: skip


def _terrain(t) -> dict[str, np.ndarray]:
    ny, nx = t.shape
    sy, sx = max(1, -(-ny // MAX_NODES)), max(1, -(-nx // MAX_NODES))
    return {
        "terrain_x": t.x0_m + np.arange(0, nx, sx) * t.dx_m,
        "terrain_y": t.y0_m + np.arange(0, ny, sy) * t.dy_m,
        "terrain_z": t.heights_m[::sy, ::sx].astype(np.float32),
        "crs": np.array(t.crs or ""),
        "offset_m": np.array(t.offset_m, dtype=float),
    }


def _shapes(sc) -> dict[str, np.ndarray]:
    from .exports import _blocks, _zones  # the outlines the exports draw

    kind, form, name, floor, top, ring_of, rings = [], [], [], [], [], [], []
    for n, (bname, brings, roof) in enumerate(_blocks(sc)):
        kind.append("building")
        form.append("box" if n < len(sc.buildings) else "prism")
        name.append(bname or "building")
        floor.append(np.nan)
        top.append(roof)
        for r in brings:
            ring_of.append(len(kind) - 1)
            rings.append(np.asarray(r, dtype=float))
    for zname, zrings, zfloor, ztop, zone in _zones(sc):
        kind.append("no_fly")
        form.append(zone.shape if zone is not None else "prism")
        name.append(zname or "no-fly zone")
        floor.append(zfloor)
        top.append(ztop)
        for r in zrings:
            ring_of.append(len(kind) - 1)
            rings.append(np.asarray(r, dtype=float))
    start = np.concatenate([[0], np.cumsum([len(r) for r in rings], dtype=int)]).astype(int)
    return {
        "shape_kind": np.array(kind, dtype=str),
        "shape_form": np.array(form, dtype=str),
        "shape_name": np.array(name, dtype=str),
        "shape_floor": np.array(floor, dtype=float),
        "shape_top": np.array(top, dtype=float),
        "ring_of": np.array(ring_of, dtype=int),
        "ring_start": start,
        "ring_xy": np.vstack(rings) if rings else np.zeros((0, 2)),
        "threat_center": np.array([t.center_m for t in sc.threats], dtype=float).reshape(-1, 3),
        "threat_radius": np.array([t.radius_m for t in sc.threats], dtype=float),
        "threat_name": np.array([t.name or "threat" for t in sc.threats], dtype=str),
    }


def _series(o) -> dict[str, np.ndarray]:
    from flightsim.trajectory import cross_track

    log = o.log
    if log is None or not len(log.t):
        return {"flown": np.array(False)}
    dt = float(log.t[1] - log.t[0]) if len(log.t) > 1 else 1.0
    step = max(1, round(1.0 / (SERIES_HZ * dt)))
    i = np.unique(np.append(np.arange(0, len(log.t), step), len(log.t) - 1))
    out = {
        "flown": np.array(True),
        "t": log.t[i],
        "pos": log.pos[i],
        "pos_sp": log.pos_sp[i],
        "vel": log.vel[i],
        "wind": log.wind[i],
        "terrain": log.terrain_m[i],
        "clearance": log.clearance[i],
        "tilt_deg": np.degrees(log.tilt[i]),
        "speed": np.linalg.norm(log.vel[i], axis=1),
        "cross_track": cross_track(log.reference, log.pos[i]),
        "battery_soc": log.battery_soc[i],
        "battery_v": log.battery_v[i],
        "battery_a": log.battery_a[i],
        "ref_curve": log.reference.curve[:: max(1, len(log.reference.curve) // 4000)],
    }
    for name in ("est_pos", "est_sigma_pos"):  # the navigation estimate, on logs that have it
        a = getattr(log, name, None)
        if a is not None and np.shape(a)[:1] == log.t.shape:
            out[name] = np.asarray(a, dtype=float)[i]
    return out


def flight_arrays(o) -> dict[str, np.ndarray]:
    """Every array of ``flight.npz`` for an outcome (the module docstring)."""
    sc, m = o.scene, o.scene.mission
    curve = np.asarray(o.plan.curve, dtype=float)
    return {
        "format": np.array(FORMAT),
        "run": np.array(f"{sc.name}-{o.algorithm}-{o.seed}"),
        **_terrain(sc.terrain),
        "start": np.array(m.start_m, dtype=float),
        "goal": np.array(m.goal_m, dtype=float),
        "takeoff": np.array(m.takeoff_m, dtype=float),
        "landing": np.array(m.landing_m, dtype=float),
        "plan_curve": curve,
        "plan_nodes": np.asarray(o.plan.nodes, dtype=float),
        "plan_ground": sc.terrain.height(curve[:, :2]),
        **_shapes(sc),
        **_series(o),
    }


def write_flight_data(path: Path, o) -> Path:
    """Write ``flight.npz`` for ``o`` to ``path`` (renamed into place when whole). Stored, not
    deflated: ``real_dem``'s is 1.05 MB written in 2 ms, against 0.82 MB in 72 ms compressed;
    a run's time matters more than a fifth of a megabyte beside a recording of several."""
    path = Path(path)
    buf = io.BytesIO()
    np.savez(buf, **flight_arrays(o))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_bytes(buf.getvalue())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@dataclass(frozen=True)
class FlightData:
    """The arrays of a ``flight.npz`` (``a``), with the shapes' outlines put back together."""

    a: dict[str, np.ndarray]
    path: Path

    @property
    def flown(self) -> bool:
        return bool(self.a.get("flown", False)) and "t" in self.a

    def __getitem__(self, key: str) -> np.ndarray:
        return self.a[key]

    def get(self, key: str):
        return self.a.get(key)

    def shapes(self) -> list[dict]:
        """Each building and no-fly zone: kind, form, name, floor, top and its rings (k, 2)."""
        a, out = self.a, []
        for s in range(len(a["shape_kind"])):
            rings = [
                a["ring_xy"][a["ring_start"][r] : a["ring_start"][r + 1]]
                for r in np.flatnonzero(a["ring_of"] == s)
            ]
            out.append(
                {
                    "kind": str(a["shape_kind"][s]),
                    "form": str(a["shape_form"][s]),
                    "name": str(a["shape_name"][s]),
                    "floor": float(a["shape_floor"][s]),
                    "top": float(a["shape_top"][s]),
                    "rings": rings,
                }
            )
        return out

    def lonlat(self, xy) -> np.ndarray | None:
        """WGS84 longitude and latitude of local points (N, 2), or None without a georeference."""
        crs = str(self.a["crs"])
        if not crs:
            return None
        from types import SimpleNamespace

        from psoba.dem import local_to_lonlat

        terrain = SimpleNamespace(crs=crs, offset_m=tuple(self.a["offset_m"]))
        return local_to_lonlat(terrain, np.atleast_2d(np.asarray(xy, dtype=float)))


def read_flight_data(path: Path) -> FlightData | None:
    """The ``flight.npz`` at ``path``, or None when there is none or it is not one (too old, cut
    short): the dossier and the comparison then say what they cannot show."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    if "format" not in a or int(a["format"]) > FORMAT or "plan_curve" not in a:
        return None
    return FlightData(a, Path(path))
