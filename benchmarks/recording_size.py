"""Recording size: a 55-minute ``m300class`` flight against the 50 MB target, and ``real_dem``'s
recording before and after thinning its time series (``validation.recording_rate``).

In one run on this machine:
- ``real_dem`` as ``validate`` runs it (PSOBA, seed 1, hard constraints, the scene's m300class
  with its 1 kg camera on ``standard`` sensors): its recording as written, and as it was written
  at full rate (every logged sample of every series, every 3σ ellipsoid: ``thin`` and
  ``periodic`` replaced by "keep all", the rest of the recording the same);
- a 55-minute flight on the same DEM, buildings, no-fly zone and threat: the real_dem plan's
  curve flown out and back (a level teardrop turn at each end) until the reference lasts ``--minutes`` (its last leg cut short),
  at the scene's cruise speed, by the same vehicle on the same sensors, judged by every check
  and recorded by ``validate``'s writer (``validation.pipeline.judge``, then
  ``validation.recording.write_recording``). Its pack's capacity is scaled (``--pack``, default
  1.6×; its mass unchanged) so that the battery does not end the flight before 55 minutes: what
  is measured is the recording of the time flown;
and prints each size, the rows logged, the flight's length and the size per flown minute.

    python benchmarks/recording_size.py [--minutes 55] [--pack 1.6]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_MB = 50.0


def _turn(curve: np.ndarray, terrain, radius: float = 40.0, half_angle_deg: float = 20.0):
    """A teardrop from the curve's last point back into it, heading the other way: out at
    ``half_angle_deg`` to the curve's last heading, round a circle of ``radius`` ahead, back in
    at the same angle; level, at least 40 m over the ground beneath it."""
    p, q = curve[-1], curve[-2]
    d = (p[:2] - q[:2]) / max(np.linalg.norm(p[:2] - q[:2]), 1e-9)
    n = np.array([-d[1], d[0]])
    a = np.radians(half_angle_deg)
    ahead = radius / np.sin(a)
    centre = p[:2] + d * ahead
    u = np.cos(a) * d + np.sin(a) * n  # the leg out, to the left of the curve's heading
    t1 = p[:2] + u * radius / np.tan(a)  # where it touches the circle
    ang0 = np.arctan2(*(t1 - centre)[::-1])
    sweep = np.linspace(0.0, -(np.pi + 2 * a), 60)  # clockwise round the far side of the circle
    arc = centre + radius * np.column_stack([np.cos(ang0 + sweep), np.sin(ang0 + sweep)])
    xy = np.vstack([np.linspace(p[:2], t1, 12)[1:], arc[1:], np.linspace(arc[-1], p[:2], 12)[1:]])
    z = max(p[2], float(terrain.height(xy).max()) + 40.0)
    out, k = 11, len(xy)  # the legs' points: xy[:out] out, xy[k - out:] back
    lift = np.interp(np.arange(k), [-1, out - 1, k - out - 1, k], [p[2], z, z, p[2]])
    return np.column_stack([xy, lift])


def _looped(curve: np.ndarray, terrain, ref_s: float, minutes: float) -> np.ndarray:
    """The curve out and back, a teardrop turn at each end, until ``minutes`` at about
    ``ref_s`` a leg; the last leg cut short."""
    legs = minutes * 60.0 / ref_s
    parts, k, leg = [curve], 1, curve
    while k < legs:
        parts.append(_turn(leg, terrain))
        leg = leg[::-1]
        take = len(leg) if k + 1 <= legs else max(2, int((legs - k) * len(leg)))
        parts.append(leg[1:take])
        k += 1
    return np.vstack(parts)


def _record(o, path: Path, full_rate: bool = False) -> tuple[float, float]:
    """Write ``o``'s recording; its size (MB) and the seconds taken."""
    import validation.recording_rate as rate
    import validation.recording_series as series
    from validation.recording import write_recording

    saved = rate.thin, rate.periodic, series.thin
    if full_rate:  # every sample, as the recording was written before it was thinned
        rate.thin = series.thin = lambda t, *rest, **kw: np.arange(len(t))
        rate.periodic = lambda t, period_s, keep: np.arange(len(t))
    try:
        t = time.perf_counter()
        write_recording(path, o)
        return path.stat().st_size / 1e6, time.perf_counter() - t
    finally:
        rate.thin, rate.periodic, series.thin = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=55.0)
    ap.add_argument("--pack", type=float, default=1.6, help="the pack's capacity, times its own")
    args = ap.parse_args()

    from flightsim.parts import scene_loadout
    from flightsim.trajectory import SpeedLimits, timed_reference
    from psoba.planner import PlanParams
    from psoba.scene import load_scene
    from validation.pipeline import judge, run

    scene = load_scene("real_dem")
    o = run(scene, params=PlanParams(constraints="hard"))  # as validate plans by default
    with tempfile.TemporaryDirectory() as tmp:
        full_mb, _ = _record(o, Path(tmp) / "full.rrd", full_rate=True)
        mb, rec_s = _record(o, Path(tmp) / "thin.rrd")
    flown = o.log.duration_s
    print(
        f"real_dem: {flown:.0f} s flown by {o.vehicle.spec.name} on {o.sensors.name} sensors; "
        f"recording at full rate {full_mb:.1f} MB, thinned {mb:.1f} MB "
        f"({full_mb / mb:.1f}× smaller, written in {rec_s:.2f} s)"
    )

    speed = SpeedLimits(cruise_mps=scene.mission.cruise_speed_mps)
    curve = o.plan.curve  # a leg and its turn: the time each adds
    leg_s = timed_reference(np.vstack([curve, _turn(curve, scene.terrain)[:-1]]), speed).duration_s
    plan = dataclasses.replace(
        o.plan, curve=_looped(o.plan.curve, scene.terrain, leg_s, args.minutes)
    )
    load = scene_loadout(scene)
    pack = dataclasses.replace(load.spec.pack, capacity_ah=load.spec.pack.capacity_ah * args.pack)
    load = dataclasses.replace(load, spec=dataclasses.replace(load.spec, pack=pack))
    t = time.perf_counter()
    long = judge(scene, plan, o.seed, vehicle=load, sensors=o.sensors)
    fly_s = time.perf_counter() - t
    log = long.log
    rows = {}
    import validation.recording_series as series

    write = series.write_series

    def counted(*a, **k):
        rows.update(write(*a, **k))
        return rows

    series.write_series = counted
    import validation.recording as recording

    recording.write_series = counted
    with tempfile.TemporaryDirectory() as tmp:
        long_mb, long_rec_s = _record(long, Path(tmp) / "long.rrd")
    minutes = log.duration_s / 60.0
    print(
        f"{args.minutes:g}-minute flight (real_dem's plan out and back, {plan.curve.shape[0]} "
        f"curve points, pack ×{args.pack:g}): {log.duration_s:.0f} s flown "
        f"({log.status.value}, verdict {long.verdict}) in {fly_s:.0f} s; {len(log.t)} log rows "
        f"at {log.t.size / log.duration_s:.0f} Hz, {sum(rows.values())} series rows recorded "
        f"in {long_rec_s:.1f} s"
    )
    ok = "met" if long_mb < TARGET_MB else "NOT met"
    print(
        f"  recording {long_mb:.1f} MB (target < {TARGET_MB:g} MB: {ok}), "
        f"{long_mb / minutes:.2f} MB per flown minute (real_dem: {mb / (flown / 60):.2f} thinned, "
        f"{full_mb / (flown / 60):.2f} at full rate)"
    )


if __name__ == "__main__":
    main()
