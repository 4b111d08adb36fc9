"""Filter speed: the navigation filter's cost per 100 Hz tick and per log sample, beside the bare
JSBSim step of each vehicle.

In one run on this machine, for each vehicle of ``flightsim.vehicles``:
- bare JSBSim: ``FGFDMExec.run()`` of the vehicle's model at its rate with fixed motor commands
  in a hover (as ``benchmarks/flight_speed.py``), before and after the filter is timed;
- the filter: the ``real_dem`` plan (PSOBA, seed 1) is flown once in calm air on ``--sensors``
  (default ``standard``), recording what reaches the filter: at every filter tick the IMU's
  summed deltas and the sensor samples taken there, at every log sample the true state. The
  navigator as it stood when the flight started (aligned) is then copied and the recording
  replayed into the copy: the ticks (``Navigator._filter``: the EKF's prediction, the fusions,
  the output's correction or replay) and the log samples' 1σ and NEES (as ``fly`` computes them,
  ``flightsim.nav_log.UncertaintyLog``: recorded at each sample, computed in batches; beside it
  ``Navigator.uncertainty``, one sample at a time), the whole in the process's CPU time, each call on the wall
  clock (``time.perf_counter``, less the timer's own cost) to split the two; and the EKF's
  prediction alone (``Ekf.predict6`` on the same deltas, CPU time). Each replay is run
  ``--repeat`` times, the least taken.

Printed per vehicle: microseconds per tick (prediction; fusions and bookkeeping), per log sample,
and the filter's cost per physics step (the ticks' and the samples' over the flight's steps) as
a ratio to the bare step. The IMU's sampling and the output predictor, run every physics step,
are not the filter and are not counted (``flight_speed.py`` times the whole loop). The machine
(CPU, cores) and its load (``os.getloadavg``) are printed with the figures.

    python benchmarks/filter_speed.py [--vehicle f450] [--sensors standard] [--repeat 3]
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import time


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def record(scene, ref, load, sensors):
    """Fly once; (the navigator aligned at the flight's start, the ticks, the log samples, the
    flight's physics steps)."""
    from flightsim.nav import Navigator as cls
    from flightsim.nav_log import UncertaintyLog
    from flightsim.sim import fly_scene
    from psoba.scene import Wind

    events: list = []
    start: list = []
    filt, begin, note = cls._filter, cls.start, UncertaintyLog.note

    def on_start(self, *a, **k):
        begin(self, *a, **k)
        start.append(copy.deepcopy(self, {id(self.force): self.force}))

    def on_filter(self):
        k = self.tick
        fresh = [item for item in self.queue if item[0] == k]
        events.append((0, self.j, k, self.deltas[-1][1], fresh))
        filt(self)

    def on_note(self, s):
        events.append((1, self.nav.j, self.nav.f_last, s))
        return note(self, s)

    cls.start, cls._filter, UncertaintyLog.note = on_start, on_filter, on_note
    try:
        log = fly_scene(scene, ref, Wind(), seed=1, load=load, sensors=sensors)
    finally:
        cls.start, cls._filter, UncertaintyLog.note = begin, filt, note
    flight = [e for e in events if e[0] == 1 or e[1] > 0]  # the alignment's ticks are not replayed
    return start[0], flight, log.steps


def replay(nav0, events) -> tuple[float, float, float, float]:
    """Feed ``events`` into a copy of ``nav0``: (CPU seconds of the whole, wall seconds of the
    ticks, of the log samples as ``fly`` computes them (``UncertaintyLog``: recorded, then in
    batches), and of ``Navigator.uncertainty`` at the same samples one at a time; each call
    timed, the timer's own cost taken off; the last not in the CPU time)."""
    from flightsim.log import LogBuffer
    from flightsim.nav_log import UncertaintyLog

    nav = copy.deepcopy(nav0, {id(nav0.force): nav0.force})
    deltas, queue, filt, unc = nav.deltas, nav.queue, nav._filter, nav.uncertainty
    log = LogBuffer(sum(e[0] for e in events) + 1, nav=True)
    nlog = UncertaintyLog(nav, log)
    clock = time.perf_counter
    t = clock()
    for _ in range(1000):
        clock()
    timer = (clock() - t) / 1000.0
    tick_s = log_s = one_s = cpu_one = 0.0
    cpu = time.process_time()
    for e in events:
        if e[0] == 0:
            nav.j, nav.tick = e[1], e[2]
            deltas.append((e[2], e[3]))
            queue.extend(e[4])
            t = clock()
            filt()
            tick_s += clock() - t - timer
        else:
            nav.j, nav.f_last = e[1], e[2]
            t = clock()
            nlog.note(e[3])
            log_s += clock() - t - timer
            log.n += 1
            c = time.process_time()
            t = clock()
            unc(e[3])
            one_s += clock() - t - timer
            cpu_one += time.process_time() - c
    t = clock()
    nlog.flush()
    log_s += clock() - t
    return time.process_time() - cpu - cpu_one, tick_s, log_s, one_s


def predict_only(nav0, events) -> float:
    ekf = copy.deepcopy(nav0.ekf)
    dt, predict = nav0.tick_dt, ekf.predict6
    ds = [e[3] for e in events if e[0] == 0]
    t = time.process_time()
    for d in ds:
        predict(d, dt)
    return time.process_time() - t


def main() -> None:
    from flightsim.vehicles import VEHICLES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="real_dem")
    ap.add_argument("--bare-steps", type=int, default=100_000)
    ap.add_argument("--vehicle", choices=list(VEHICLES), help="only this vehicle (default: all)")
    ap.add_argument("--sensors", default="standard", help="a sensor profile with the filter")
    ap.add_argument("--repeat", type=int, default=3, help="replays of each kind (the least kept)")
    args = ap.parse_args()

    from flight_speed import bare_model  # the same bare side as the flight's benchmark

    from flightsim.trajectory import timed_reference
    from flightsim.vehicles import Loadout
    from psoba.planner import plan
    from psoba.scene import load_scene

    print(f"machine: {_cpu()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print("load average (1, 5, 15 min) at the start: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    scene = load_scene(args.scene)
    ref = timed_reference(plan(scene, "psoba", rng=1).curve)
    for name in [args.vehicle] if args.vehicle else list(VEHICLES):
        load = Loadout(VEHICLES[name])
        q, bare_step = bare_model(load, args.bare_steps)
        nav0, events, steps = record(scene, ref, load, args.sensors)
        n_tick = sum(1 for e in events if e[0] == 0)
        n_log = len(events) - n_tick
        before = bare_step()
        runs = [replay(nav0, events) for _ in range(args.repeat)]
        pred = min(predict_only(nav0, events) for _ in range(args.repeat))
        after = bare_step()
        bare = 0.5 * (before + after)
        cpu, ticks, logs, ones = min(runs)
        per_tick, per_log = ticks / n_tick, logs / n_log
        per_step = cpu / steps
        print(
            f"{name}: bare JSBSim at {q.rate_hz:g} Hz: {bare * 1e6:.2f} µs a step "
            f"({before * 1e6:.2f} before, {after * 1e6:.2f} after the replays)"
        )
        print(
            f"{name}: {args.sensors} filter over {args.scene}: {n_tick} ticks of "
            f"{steps / n_tick:.1f} physics steps, {n_log} log samples"
        )
        print(
            f"{name}:   per 100 Hz tick {per_tick * 1e6:6.2f} µs "
            f"(prediction {pred / n_tick * 1e6:.2f}, fusions and bookkeeping "
            f"{per_tick * 1e6 - pred / n_tick * 1e6:.2f}); per log sample (1σ, NEES) {per_log * 1e6:6.2f} µs "
            f"(one at a time, Navigator.uncertainty: {ones / n_log * 1e6:.2f} µs)"
        )
        print(
            f"{name}:   the filter per physics step (CPU time of the replay over the flight's "
            f"steps) {per_step * 1e6:.2f} µs = "
            f"{per_step / bare:.2f} bare JSBSim steps"
        )
    print("load average (1, 5, 15 min) at the end: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
