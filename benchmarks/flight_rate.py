"""The physics rate per vehicle: does halving the step change the flight?

For each vehicle of ``flightsim.vehicles``, flown at its spec's rate (``VehicleSpec.rate_hz``;
``--rate``: another) and at twice it, under its own cascade (built for the rate flown):
- the cascade's step responses in JSBSim (``flightsim.tuning.jsbsim_steps``: a 5 m climb and
  a 10 m sideways step from a hover): overshoot (%) and settling time (s);
- the ``real_dem`` plan (PSOBA, seed 1) flown twice: in calm air on the true state, and
  ("windy") in a 6.3 m/s wind with moderate turbulence (severity 3, 8 m/s at 20 ft) on the
  ``standard`` sensors and the navigation filter (seed 1: the turbulence is the same at both
  rates, the sensors' noise is drawn per step): the cross-track RMS and largest (m), the largest
  tilt (°), the least clearance over the terrain (m), the energy drawn (Wh), the exit, the ESC
  commands' mean change between logged samples, and on sensors the navigation's position
  error RMS (m);
and prints each figure at both rates, their difference and the tolerance it is held to.

    python benchmarks/flight_rate.py [--vehicle m300class] [--rate 250]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

# figure → tolerance on the difference between the two rates
TOLERANCE = {
    "overshoot_pct": 2.0,
    "settling_s": 0.25,
    "xt_rms_m": 0.01,
    "xt_max_m": 0.03,
    "tilt_max_deg": 0.5,
    "clearance_min_m": 0.05,
    "energy_wh": 0.01,  # as a fraction of the energy
    "esc_change": 0.005,  # the ESC commands' mean change from one logged sample to the next
    "nav_rms_m": 0.05,  # the navigation's position error (sensors: other noise at each rate)
}


def figures(name: str, rate_hz: float, scene, ref) -> dict[str, float | str]:
    from flightsim.sim import fly_scene
    from flightsim.trajectory import cross_track
    from flightsim.tuning import jsbsim_steps
    from flightsim.vehicles import VEHICLES, Loadout
    from psoba.scene import Wind

    load = Loadout(VEHICLES[name])
    out: dict[str, float | str] = {}
    for step, fig in jsbsim_steps(load.plant, load.spec.gains, rate_hz, name).items():
        out[f"{step}: overshoot_pct"] = fig["overshoot_pct"]
        out[f"{step}: settling_s"] = fig["settling_s"]
    windy = Wind(steady_mps=(6.0, 2.0, 0.0), turbulence=3, turbulence_wind_mps=8.0)
    for label, wind, sensors in (("real_dem", Wind(), "ideal"), ("windy", windy, "standard")):
        log = fly_scene(
            scene, ref, wind, seed=1, load=load, rate_hz=rate_hz, sensors=sensors, sensor_seed=1
        )
        xt = cross_track(log.reference, log.pos)
        out[f"{label}: xt_rms_m"] = math.sqrt(float(np.mean(xt**2)))
        out[f"{label}: xt_max_m"] = float(xt.max())
        c = np.clip(np.cos(log.att[:, 0]) * np.cos(log.att[:, 1]), -1, 1)
        out[f"{label}: tilt_max_deg"] = float(np.degrees(np.arccos(c)).max())
        out[f"{label}: clearance_min_m"] = float((log.pos[:, 2] - log.terrain_m).min())
        out[f"{label}: energy_wh"] = log.energy_used_wh
        out[f"{label}: exit"] = log.status.value
        out[f"{label}: esc_change"] = float(np.abs(np.diff(log.esc, axis=0)).mean())
        if sensors != "ideal":
            err = np.linalg.norm(log.est_pos - log.pos, axis=1)
            out[f"{label}: nav_rms_m"] = math.sqrt(float(np.mean(err**2)))
    return out


def main() -> None:
    from flightsim.trajectory import timed_reference
    from flightsim.vehicles import VEHICLES
    from psoba.planner import plan
    from psoba.scene import load_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", choices=list(VEHICLES), help="only this vehicle (default: all)")
    ap.add_argument("--rate", type=float, help="the rate tested, Hz (default: each vehicle's own)")
    args = ap.parse_args()
    scene = load_scene("real_dem")
    ref = timed_reference(plan(scene, "psoba", rng=1).curve)
    ok = True
    for name in [args.vehicle] if args.vehicle else list(VEHICLES):
        own_rate = VEHICLES[name].rate_hz
        rate = args.rate or own_rate
        # a rate below the vehicle's own is refused by the vehicle: lower its floor for the test
        VEHICLES[name] = dataclasses.replace(VEHICLES[name], rate_hz=min(rate, own_rate))
        coarse, fine = figures(name, rate, scene, ref), figures(name, 2.0 * rate, scene, ref)
        own = " (its rate)" if rate == own_rate else f" (its rate is {own_rate:g} Hz)"
        print(f"{name}: at {rate:g} Hz{own} against {2 * rate:g} Hz")
        for key, a in coarse.items():
            b = fine[key]
            if isinstance(a, str):
                same = a == b
                print(f"  {key:40s} {a:>10s} {b:>10s}   {'same' if same else 'DIFFERENT'}")
                ok &= same
                continue
            tol = TOLERANCE[key.split(": ")[1]]
            if key.endswith("energy_wh"):
                tol *= b
            diff = abs(a - b)
            ok &= diff <= tol
            print(f"  {key:40s} {a:10.4f} {b:10.4f}   |Δ| {diff:.4f} (tolerance {tol:.4f})")
    print("every figure within its tolerance" if ok else "NOT every figure within its tolerance")


if __name__ == "__main__":
    main()
