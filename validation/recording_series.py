"""The flight's time series in the Rerun recording, at the rates of ``validation.recording_rate``
(``docs/design.md``, "The Rerun recording"): the vehicle's pose, the setpoint, the ``metrics/…``
scalars with their limits, and on sensors the navigation (``validation.recording_nav``).

``TOLERANCE`` is, per series, how far the thinned line may stray from the full-rate one.
"""

from __future__ import annotations

import math

import numpy as np

from flightsim.trajectory import cross_track

from .recording_nav import has_navigation, write_navigation
from .recording_rate import POSE_FLOOR_S, crossings, moments, near, thin

# how far each thinned series may stray from every full-rate sample, in its unit
TOLERANCE = {
    "position": 0.05,  # m: flight/vehicle, flight/setpoint
    "quaternion": 0.002,  # per component: about 0.23°
    "clearance": 0.05,  # m
    "tilt": 0.1,  # deg
    "speed": 0.05,  # m/s
    "cross_track": 0.05,  # m
    "esc": 0.02,  # command, of 0 to 1
    "soc": 0.001,  # of 1
    "voltage_v": 0.05,  # V
    "current_a": 1.0,  # A
    "power_w": 25.0,  # W
}
LIMITS = (  # entity, the check whose limit it draws, the series it bounds
    ("metrics/clearance/limit", "flown_terrain_clearance", "clearance"),
    ("metrics/tilt/limit", "flown_tilt", "tilt"),
    ("metrics/cross_track/limit", "cross_track", "cross_track"),
    ("metrics/altitude_agl/ceiling", "flown_ceiling", "clearance"),
)


def send(rec, ent: str, t: np.ndarray, idx: np.ndarray, **columns) -> int:
    """Send the rows ``idx`` of ``Scalars`` (``scalars=…``) or of another archetype's columns
    (``archetype=…`` with its columns) on ``sim_time``; returns the rows sent."""
    import rerun as rr

    arch = columns.pop("archetype", rr.Scalars)
    rec.send_columns(
        ent,
        indexes=[rr.TimeColumn("sim_time", duration=t[idx])],
        columns=arch.columns(**{k: np.asarray(v)[idx] for k, v in columns.items()}),
    )
    return len(idx)


def full_rate(o, limit: dict[str, float], bounded: dict[str, np.ndarray]) -> np.ndarray:
    """The samples of ``o``'s log every series logs at full rate: near its moments
    (``recording_rate.moments``) and its limits' crossings, and wherever a series with a limit
    (``bounded``: clearance, tilt, cross-track) is beyond it."""
    t = o.log.t
    when = moments(o)
    broken = np.zeros(len(t), bool)
    for _, check_id, key in LIMITS:
        lim = limit.get(check_id, math.nan)
        if math.isfinite(lim):
            when += crossings(t, bounded[key], lim)
            low = check_id == "flown_terrain_clearance"  # a minimum; the others are maxima
            broken |= bounded[key] < lim if low else bounded[key] > lim
    return near(t, when) | broken


def quaternions(att: np.ndarray) -> np.ndarray:
    """The (K, 4) ENU attitude quaternions (x, y, z, w) of a log's roll/pitch/yaw (K, 3) (ENU/FLU),
    through JSBSim's NED angles for the one composition we trust."""
    from flightsim.frames import attitude_enu

    return attitude_enu(att[:, 0], -att[:, 1], np.pi / 2 - att[:, 2]).as_quat()


def write_series(rec, o, limit: dict[str, float]) -> dict[str, int]:
    """Log the flight's ``sim_time`` series of ``o`` into ``rec``, with ``limit`` the checks'
    limits by id; returns the rows logged per entity."""
    import rerun as rr

    log, sc = o.log, o.scene
    t = log.t
    size = max(0.45, sc.terrain.width_m / 400)  # drawn larger than life on a large scene
    clear = log.clearance
    tilt = np.degrees(log.tilt)
    xt = cross_track(log.reference, log.pos)
    series = {  # entity: values, tolerance key
        "metrics/clearance/flown": (clear, "clearance"),
        "metrics/altitude_agl/flown": (clear, "clearance"),
        "metrics/tilt/flown": (tilt, "tilt"),
        "metrics/speed/flown": (np.linalg.norm(log.vel, axis=1), "speed"),
        "metrics/speed/reference": (np.linalg.norm(log.vel_sp, axis=1), "speed"),
        "metrics/cross_track/error": (xt, "cross_track"),
    }
    for i, name in enumerate(("FR", "AL", "FL", "AR")):
        series[f"metrics/esc/{name}"] = (log.esc[:, i], "esc")
    if np.isfinite(log.battery_soc).any():
        series["metrics/battery/soc"] = (log.battery_soc, "soc")
        series["metrics/battery/voltage_v"] = (log.battery_v, "voltage_v")
        series["metrics/battery/current_a"] = (log.battery_a, "current_a")
        series["metrics/battery/power_w"] = (log.battery_v * log.battery_a, "power_w")
    full = full_rate(o, limit, {"clearance": clear, "tilt": tilt, "cross_track": xt})
    rows: dict[str, int] = {}

    quat = quaternions(log.att)
    pose = np.column_stack([log.pos, quat])
    tol = [TOLERANCE["position"]] * 3 + [TOLERANCE["quaternion"]] * 4
    idx = thin(t, pose, tol, full, POSE_FLOOR_S)
    rows["flight/vehicle"] = send(
        rec, "flight/vehicle", t, idx, archetype=rr.Transform3D, translation=log.pos,
        quaternion=quat,
    )  # fmt: skip
    rec.log(
        "flight/vehicle/body",
        rr.Boxes3D(half_sizes=[(size, size, size / 5)], colors=[(20, 20, 20)]),
        static=True,
    )
    rec.log(
        "flight/vehicle/heading",
        rr.Arrows3D(vectors=[(2 * size, 0, 0)], colors=[(255, 0, 0)]),
        static=True,
    )
    idx = thin(t, log.pos_sp, TOLERANCE["position"], full, POSE_FLOOR_S)
    rows["flight/setpoint"] = send(
        rec, "flight/setpoint", t, idx, archetype=rr.Points3D, positions=log.pos_sp,
        radii=np.full(len(t), size / 2),
    )  # fmt: skip
    done: dict[int, np.ndarray] = {}  # a series drawn twice (clearance as height) thinned once
    for ent, (values, key) in series.items():
        if id(values) not in done:
            done[id(values)] = thin(t, values, TOLERANCE[key], full)
        rows[ent] = send(rec, ent, t, done[id(values)], scalars=values)
    ends = np.array([0, len(t) - 1]) if len(t) > 1 else np.array([0])
    for ent, check_id, _ in LIMITS:  # a constant: its two ends draw it
        if check_id in limit and math.isfinite(limit[check_id]):
            rows[ent] = send(rec, ent, t, ends, scalars=np.full(len(t), limit[check_id]))
    if has_navigation(log):
        rows.update(write_navigation(rec, log, size, full))
    return rows
