"""End-to-end speed of the main job: ``validate --scene real_dem`` as a user runs it, stage by
stage, against bare JSBSim flying the same simulated time.

Runs the command (``validation.cli.main``, default arguments but ``--out`` and ``--quiet``) in a
fresh Python process, with timers wrapped around the functions the command calls, and prints the
time of every stage, each exclusive of the others and of the modules first imported inside it:

    imports     every module's first import (outermost ``import`` statements only), wherever it
                happens (at start-up or inside a stage)
    scene       ``psoba.scene.load_scene``
    planning    ``psoba.planner.plan``
    flight      ``flightsim.sim.fly``: building the vehicle is "the rest"
    checks      ``validation.flown.flight_checks``
    recording   ``validation.recording.write_recording``
    exports     ``validation.exports.write_exports``
    flight.npz  ``validation.dossier_data.write_flight_data``
    report      ``validation.pipeline.build_report``
    the rest    the process's wall time less all of the above (the interpreter's start, the
                flight reference, the vehicle, the staging folder, report.json's text, moving
                the outputs into place)

then, in the same process after the command, the bare JSBSim time of the same simulated
duration: ``FGFDMExec.run()`` of the model the flight flew (``flightsim.parts.make_vehicle`` of
the scene with the same load and physics rate), hovering at fixed motor commands, for as many steps as the flight took; and the
ratio flight / bare (target ≤ 1.8×); for a vehicle flown at another rate than 500 Hz, also the
same model at 500 Hz for the same flown time (the F450's rate), beside it. Also the recording's size (target < 50 MB for a 55-minute
flight: ``benchmarks/recording_size.py``).

    python benchmarks/validate_speed.py [--scene real_dem]
"""

from __future__ import annotations

import argparse
import builtins
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STAGES = (
    ("imports", None, None),
    ("scene", "psoba.scene", "load_scene"),
    ("planning", "validation.pipeline", "plan"),
    ("planning", "validation.replan", "plan"),  # the plans of every attempt (``--replan``)
    ("flight", "validation.pipeline", "fly"),
    ("checks", "validation.pipeline", "flight_checks"),
    ("recording", "validation.recording", "write_recording"),
    ("exports", "validation.exports", "write_exports"),
    ("flight.npz", "validation.dossier_data", "write_flight_data"),
    ("report", "validation.pipeline", "build_report"),
)


class _Clock:
    """Exclusive times: a region's time less the regions opened inside it."""

    def __init__(self) -> None:
        self.total = {name: 0.0 for name, _, _ in STAGES}
        self._inner = [0.0]  # per open region: the time of the regions inside it

    def timed(self, name, fn, *args, **kwargs):
        self._inner.append(0.0)
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            elapsed = time.perf_counter() - t
            self.total[name] += elapsed - self._inner.pop()
            self._inner[-1] += elapsed


def _child(scene: str, out: str) -> None:
    start = time.perf_counter()
    clock = _Clock()  # the interpreter's start before this is in "the rest"
    real_import = builtins.__import__

    def timed_import(name, globals=None, locals=None, fromlist=(), level=0):
        if name in sys.modules and not fromlist:  # already loaded: no time worth a region
            return real_import(name, globals, locals, fromlist, level)
        before = len(sys.modules)
        clock._inner.append(0.0)
        t = time.perf_counter()
        try:
            return real_import(name, globals, locals, fromlist, level)
        finally:
            elapsed = time.perf_counter() - t
            inner = clock._inner.pop()
            if len(sys.modules) > before:  # something was loaded: an import's cost
                clock.total["imports"] += elapsed - inner
                clock._inner[-1] += elapsed
            else:  # a name looked up: nothing to count, but keep what ran inside
                clock._inner[-1] += inner

    builtins.__import__ = timed_import
    import importlib

    seen: dict = {}

    def wrap(stage, module, attr):
        mod = importlib.import_module(module)
        fn = getattr(mod, attr)

        def wrapped(*args, **kwargs):
            if stage == "flight":
                seen["craft"], seen["scene"] = args[0], args[3]
            result = clock.timed(stage, fn, *args, **kwargs)
            if stage == "flight":
                seen["steps"], seen["flown_s"] = result.steps, result.duration_s
            return result

        setattr(mod, attr, wrapped)

    from validation import cli

    for stage, module, attr in STAGES[1:]:
        wrap(stage, module, attr)
    code = cli.main(["--scene", scene, "--out", out, "--quiet"])
    wall, end = time.perf_counter() - start, time.time()
    builtins.__import__ = real_import

    from flightsim.parts import make_vehicle

    craft = seen["craft"]  # the bare model: the vehicle flown, built afresh at the same rate
    u = craft.load.plant.hover_throttle

    def bare_s(rate_hz: float, steps: int) -> float:
        """``steps`` bare ``FGFDMExec.run()`` calls of the model at ``rate_hz``, hovering at fixed
        motor commands: their wall time, s."""
        bare = make_vehicle(seen["scene"], rate_hz, load=craft.load)
        bare.reset(0.0, 0.0, 500.0, 0.0, 0.0, u, seed=0)
        bare.set_turbulence(0, 0.0)
        bare.set_motors((u, u, u, u))
        run = bare.fdm.run
        t = time.perf_counter()
        for _ in range(steps):
            run()
        return time.perf_counter() - t

    own_s = bare_s(craft.rate_hz, seen["steps"])
    fine_steps = round(seen["steps"] * 500.0 / craft.rate_hz)
    # the same model and flown time at the F450's 500 Hz, beside it
    fine_s = bare_s(500.0, fine_steps) if craft.rate_hz != 500.0 else None
    print(
        json.dumps(
            {
                "exit": code,
                "wall_in_process": wall,
                "end": end,
                "stages": clock.total,
                "steps": seen["steps"],
                "flown_s": seen["flown_s"],
                "rate_hz": craft.rate_hz,
                "vehicle": craft.spec.name,
                "bare_s": own_s,
                "bare_500_s": fine_s,
                "steps_500": fine_steps,
            }
        )
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="real_dem")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args.scene, args.child)
        return
    root = Path(__file__).resolve().parents[1]
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
    }
    with tempfile.TemporaryDirectory() as tmp:
        t = time.time()
        proc = subprocess.run(
            [sys.executable, __file__, "--scene", args.scene, "--child", tmp],
            capture_output=True,
            text=True,
            env=env,
        )
        if proc.returncode != 0:
            sys.exit(f"validate failed: {proc.stderr.strip()}")
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        wall = r["end"] - t  # from the process's launch to the command's return
        if r["exit"] not in (0, 1):
            sys.exit(f"validate exited {r['exit']}: {proc.stderr.strip()}")
        size = (Path(tmp) / f"{args.scene}.rrd").stat().st_size / 1e6
    st = r["stages"]
    rest = wall - sum(st.values())
    print(
        f"validate --scene {args.scene}: {wall:.2f} s wall in a fresh process, exit {r['exit']}; "
        f"{r['flown_s']:.0f} s flown by {r['vehicle']} at {r['rate_hz']:g} Hz ({r['steps']} steps)"
    )
    for name, s in [*st.items(), ("the rest", rest)]:
        print(f"  {name:<11} {s:6.2f} s  {100 * s / wall:5.1f} %")
    print(
        f"  bare JSBSim, {r['steps']} steps of the same model: {r['bare_s']:.2f} s; "
        f"flight / bare = {st['flight'] / r['bare_s']:.2f}× (target ≤ 1.8×)"
    )
    if r["bare_500_s"] is not None:
        print(
            f"  the same model at 500 Hz for the same flown time ({r['steps_500']} steps): "
            f"{r['bare_500_s']:.2f} s; flight / that = {st['flight'] / r['bare_500_s']:.2f}×"
        )
    non_flight = wall - st["flight"] - st["planning"]
    print(f"  all but planning and flight: {non_flight:.2f} s")
    print(f"  recording {size:.1f} MB for {r['flown_s']:.0f} s flown")


if __name__ == "__main__":
    main()
