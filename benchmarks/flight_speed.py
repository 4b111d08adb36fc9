"""Flight speed: the closed loop's real-time factor at the vehicle's rate, and its cost against
bare JSBSim, for each vehicle.

In one run on this machine, for each vehicle of ``flightsim.vehicles``:
- bare JSBSim: ``FGFDMExec.run()`` of the vehicle's model alone at its rate
  (``VehicleSpec.rate_hz``) with fixed motor commands, in a hover: the model as it is shipped
  (the F450's own bundled flight control, its rate loop disengaged, included), without the
  system of ours that ``flightsim.fcs`` adds for a flight;
- the closed loop: ``flightsim.sim.fly_scene`` of the ``real_dem`` plan (PSOBA, seed 1) in calm
  air flown by that vehicle on the true state (``--sensors PROFILE``: on that sensor profile,
  through the navigation filter), timed around the call: building the vehicle (its model loaded
  with our system: the cascade's inner loops, and with sensors the IMU's sums, inside JSBSim's
  flight control; ``--loops python``: every loop in Python instead) and the controller, then
  the whole flight (JSBSim with the inner loops, state read-out, terrain under the vehicle,
  wind profile, battery, the position loop, the filter, logging, exit tests);
- the floor of the closed loop (with the inner loops in JSBSim): the vehicle's model with our
  system engaged, hovering on fixed setpoints, stepped with nothing in Python between the steps
  (on sensors, with the gyro's samples and the IMU's sums);
and prints steps per second of both, the real-time factor of the closed loop, and the ratio of
one closed-loop step to one bare step (targets: ≤ 1.3 on ``ideal`` sensors, ≤ 1.6 on a profile
with the navigation filter), split into the floor and the rest (what runs in Python: the
position loop, the filter, the terrain, the exits, the log).

Times are the process's CPU time (``time.process_time``), not the wall clock: on a shared
machine other processes' work then does not count against either side. The bare steps and the
floor are timed before and after the closed loop and their means taken, the bare step's two
printed (their spread says how steady the machine was).

    python benchmarks/flight_speed.py [--vehicle f450] [--sensors standard] [--loops python]
"""

from __future__ import annotations

import argparse
import math
import time


def bare_model(load, steps: int):
    """The bare side: ``load``'s vehicle model alone (the shipped model, without our flight
    control system) at its rate, hovering on fixed motor commands, and a timer of its steps:
    (the ``Quadcopter``, a callable giving the CPU time of one ``FGFDMExec.run()``, over
    ``steps`` of them)."""
    from flightsim.frames import TangentPlane
    from flightsim.vehicle import Quadcopter

    q = Quadcopter(TangentPlane(36.5, -84.0), load=load)  # at the vehicle's rate
    u = load.plant.hover_throttle
    q.reset(0.0, 0.0, 500.0, 0.0, 0.0, u, seed=0)
    q.set_turbulence(0, 0.0)
    q.set_motors((u, u, u, u))
    return q, _timer(q.fdm.run, steps)


def _timer(run, steps: int):
    """A callable giving the CPU time of one ``run()``, over ``steps`` of them."""

    def step() -> float:
        t = time.process_time()
        for _ in range(steps):
            run()
        return (time.process_time() - t) / steps

    return step


def inner_loops_model(load, steps: int, gyro_sigma: float | None = None):
    """The floor of the closed loop: the vehicle's model with our system (``flightsim.fcs``: the
    attitude and rate loops and the mixer, and with ``gyro_sigma`` the gyro's samples and the
    IMU's sums) engaged, hovering on fixed setpoints, with nothing run in Python between the
    steps; a timer of its steps, as :func:`bare_model`'s."""
    from flightsim.frames import TangentPlane
    from flightsim.parts import default_controller
    from flightsim.vehicle import Quadcopter

    q = Quadcopter(TangentPlane(36.5, -84.0), load=load)
    c = default_controller(q)
    q.use_fcs(c.fcs_system(q.motor_volts, q.esc_outputs, gyro_sigma))
    q.reset(0.0, 0.0, 500.0, 0.0, 0.0, load.plant.hover_throttle, seed=0)
    q.set_turbulence(0, 0.0)
    c.reset()
    q.fcs.start(c, q.state(), False, q.pack_ratio)
    q.fcs.setpoints(c, 0.0)
    return _timer(q.fdm.run, steps)


def main() -> None:
    from flightsim.vehicles import VEHICLES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="real_dem")
    ap.add_argument("--bare-steps", type=int, default=100_000)
    ap.add_argument("--vehicle", choices=list(VEHICLES), help="only this vehicle (default: all)")
    ap.add_argument(
        "--sensors",
        default="ideal",
        help="the sensor profile flown (default ideal: the true state; flightsim.sensors)",
    )
    ap.add_argument(
        "--loops",
        choices=["jsbsim", "python"],
        default="jsbsim",
        help="where the inner loops run (default: inside JSBSim, flightsim.fcs)",
    )
    args = ap.parse_args()

    from flightsim.sensors import sensor_profile
    from flightsim.sim import FlightConfig, fly_scene
    from flightsim.trajectory import timed_reference
    from flightsim.vehicles import Loadout
    from psoba.planner import plan
    from psoba.scene import Wind, load_scene

    scene = load_scene(args.scene)
    p = plan(scene, "psoba", rng=1)
    ref = timed_reference(p.curve)
    for name in [args.vehicle] if args.vehicle else list(VEHICLES):
        load = Loadout(VEHICLES[name])
        q, bare_step = bare_model(load, args.bare_steps)
        before = bare_step()
        floor = floor_step = None
        if args.loops == "jsbsim":  # our system alone, in the same minutes as the bare steps
            profile = sensor_profile(args.sensors)
            sigma = None
            if not profile.ideal:
                sigma = profile.imu.gyro_noise_rad_s_rthz / math.sqrt(1.0 / q.rate_hz)
            floor_step = inner_loops_model(load, args.bare_steps, sigma)
            floor = floor_step()
        t = time.process_time()
        config = FlightConfig(fcs=args.loops == "jsbsim")
        log = fly_scene(scene, ref, Wind(), seed=1, load=load, sensors=args.sensors, config=config)
        wall = time.process_time() - t
        after = bare_step()
        if floor_step is not None:
            floor = 0.5 * (floor + floor_step())
        bare = 0.5 * (before + after)
        closed = wall / log.steps
        target = 1.3 if args.sensors == "ideal" else 1.6
        print(
            f"{name}: bare JSBSim at {q.rate_hz:g} Hz: {1 / bare:9.0f} steps/s "
            f"({1 / bare / q.rate_hz:5.0f}× real time; "
            f"{1 / before:.0f} before, {1 / after:.0f} after the closed loop)"
        )
        print(
            f"{name}: closed loop on {args.scene}, {args.sensors} sensors at {log.rate_hz:g} Hz, "
            f"inner loops in {'JSBSim' if config.fcs else 'Python'}: "
            f"{1 / closed:9.0f} steps/s "
            f"({log.duration_s / wall:5.0f}× real time), {log.duration_s:.0f} s flown in {wall:.1f} s of CPU, "
            f"{log.status.value}"
        )
        print(
            f"{name}: one closed-loop step costs {closed / bare:.2f} bare JSBSim steps "
            f"(target ≤ {target})"
        )
        if floor is not None:
            print(
                f"{name}:   of which JSBSim with our inner loops alone (hovering, nothing in "
                f"Python between the steps) {floor / bare:.2f}, the rest {(closed - floor) / bare:.2f}"
                f" ({(closed - floor) * 1e6:.1f} µs a physics step)"
            )


if __name__ == "__main__":
    main()
