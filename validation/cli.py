"""The ``validate`` command: plan, fly, judge, record — and gate.

    validate --scene real_dem
    validate --scene real_dem --sensors rtk          # another sensor profile than the scene's
    validate --scene my.toml --algorithm ba --seed 7 --wind turbulence=3,15 --gates ci.toml \\
             --baseline runs/main/report.json --junit junit.xml --out runs/pr

Writes ``DIR/report.json``, ``DIR/flight.npz`` and ``DIR/<scene>.rrd`` (default DIR: ``runs/<scene>-<algorithm>-<seed>``),
and on a georeferenced scene the exports of ``validation.exports`` (mission.plan, KML, GeoJSON).
Everything is written in a hidden staging folder inside DIR and moved into place only when the
run is complete: a failed or interrupted run leaves nothing that looks finished. The moves are
made with signals held back (an interrupted run leaves DIR's earlier run whole, or this one),
report.json last; what an earlier run wrote there and this one does not (its recording, its
exports, its dossier) is removed.

``validate campaign …`` runs many seeded runs per algorithm (validation.cli_campaign); ``validate
compare A B`` sets two runs side by side (validation.compare); ``validate dossier REPORT`` (validation.dossier).

Everything the run will write is checked before planning starts (no folder where a file goes,
the folders writable or possible to make, names of letters, digits, '-' and '_', paths within
the file system's limits); staging folders of runs that were killed are removed.

Exit status: 0 flyable and every gate holds; 1 a check or gate failed; 2 bad input or usage (one
line on stderr, no traceback); 128 + the signal when stopped by one: 130 Ctrl-C (SIGINT), 143
SIGTERM, 129 SIGHUP. A closed or full standard output is not a failure of the run
(validation.process).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from psoba.dem_grid import filled_warning
from psoba.errors import InputError

from . import dispersions_cli as dispersions
from .cli_args import (  # noqa: F401 (re-exported: other modules import them from here)
    FLAG_RANGES,
    Parser,
    UsageError,
    _parser,
    check_gate_limits,
    parse_wind,
    seed_arg,
    whole_arg,
)
from .cli_text import check_table, flight_summary, plan_summary, scene_summary, verdict_line
from .dossier_provenance import input_files
from .files import check_name, check_output_file, check_output_folder, stage_name, staging
from .process import (
    deferred_signals,
    guarded_streams,
    interrupt_status,
    interrupt_words,
    raise_if_signalled,
    run_command,
    signals_raise,
)
from .weather_text import gusts_met, late_gust_warning

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
SUBCOMMANDS = {"campaign": ".cli_campaign", "compare": ".compare", "dossier": ".dossier"}


class _Bars:
    """tqdm bars for planning and flight on a terminal; nothing otherwise."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.bar = None

    def plan(self, total):
        if not self.enabled:
            return None
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc="planning", unit="it", leave=False, file=sys.stderr)
        return lambda i, f: self.bar.update(1)

    def fly(self):
        if not self.enabled:
            return None
        from tqdm import tqdm

        state = {}

        def cb(t, total):
            if "bar" not in state:
                self.close()
                state["bar"] = self.bar = tqdm(
                    total=round(total), desc="flying", unit="sim s", leave=False, file=sys.stderr
                )
            self.bar.update(1)

        return cb

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def planned_outputs(
    out: Path, scene_name: str, recording: bool, dossier: bool = False
) -> tuple[list[str], list[str]]:
    """The files a run writes in ``out``, and the temporary paths it writes on the way."""
    from .dossier_data import FLIGHT_FILE
    from .exports import EXPORTS

    # the exports are written only for a georeferenced scene; checked all the same
    names = ["report.json"] + ([f"{scene_name}.rrd"] if recording else []) + list(EXPORTS)
    names += [FLIGHT_FILE] + (["dossier.html"] if dossier else [])
    stage = stage_name()
    kept = (FLIGHT_FILE, "dossier.html")[: 1 + dossier]  # written under temporary names first
    temporary = [f"{stage}/{n}" for n in names] + [f"{stage}/.{n}.{os.getpid()}.part" for n in kept]
    if recording:
        temporary.append(f"{stage}/.{scene_name}.rrd.{os.getpid()}.part")
    return names, temporary


def check_outputs(args, scene_name: str, out: Path, inputs: dict | None = None) -> None:
    """Everything the run will write, checked before the work: InputError if any cannot be, or
    would overwrite one of the run's ``inputs`` (path → what it is: ``input_files``)."""
    check_name(
        scene_name, "the scene name", 'set name = "…" in the scene file (or rename the file)'
    )
    names, temporary = planned_outputs(out, scene_name, not args.no_recording, args.dossier)
    check_output_folder(out, names, temporary)
    read = {p.resolve(): what for p, what in (inputs or {}).items()}
    for n in names:
        if what := read.get((out / n).resolve()):
            raise InputError(
                f"--out {out}: its {n} would overwrite {what} ({out / n}); give another --out"
            )
    if args.junit:
        if what := read.get(Path(args.junit).resolve()):
            raise InputError(f"--junit {args.junit} would overwrite {what}; give another file")
        every = planned_outputs(out, scene_name, True, True)[0]  # also those a run removes
        check_output_file(Path(args.junit), "--junit", {out / n: f"its {n}" for n in every})


def _part(path: Path) -> Path:
    """The temporary name a file is written under beside its place before it is moved there."""
    return path.with_name(f".{path.name}.{os.getpid()}.part")


@contextlib.contextmanager
def _writing(flag: str, given: str):
    """An OSError while writing the file of ``flag`` as an InputError naming it."""
    try:
        yield
    except OSError as exc:
        raise InputError(
            f"{flag} {given} cannot be written ({exc.strerror or exc}: {exc.filename or given}); "
            f"give another {flag}"
        ) from None


def _probe(path: Path, flag: str) -> None:
    """Make ``path``'s folder and create (then remove) its temporary file there: what only the
    file system can say (a read-only mount, /proc) is found before any work is done."""
    part = _part(path)
    with _writing(flag, str(path)):
        path.parent.mkdir(parents=True, exist_ok=True)
        os.close(os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        part.unlink()


def stale_outputs(out: Path, scene_name: str, staged: list[Path]) -> list[str]:
    """The files in ``out`` an earlier run wrote that this run does not (an old recording, a
    mission.plan, a dossier.html beside the new report would be taken for this run's)."""
    names = planned_outputs(out, scene_name, True, True)[0]
    try:  # the recording of an earlier run of another scene
        earlier = json.loads((out / "report.json").read_text(encoding="utf-8"))["scene"]["name"]
        check_name(earlier, "", "")
        names.append(f"{earlier}.rrd")
    except (OSError, ValueError, KeyError, TypeError, InputError):
        pass
    written = {f.name for f in staged}
    return [n for n in dict.fromkeys(names) if n not in written and (out / n).is_file()]


def commit_outputs(
    out: Path, staged: list[Path], stale: list[str], junit_part: Path | None, junit: str | None
) -> None:
    """Move the staged files (report.json the last of them) into ``out`` and remove the stale
    ones; called inside validation.process.deferred_signals, so that a signal does not stop it
    half way. report.json, which says a run is complete, goes first and comes back last: a
    process killed on the way (SIGKILL) leaves a folder no report claims."""
    if junit_part is not None:
        with _writing("--junit", junit):
            os.replace(junit_part, junit)
    try:
        (out / "report.json").unlink(missing_ok=True)
        for f in staged[:-1]:
            os.replace(f, out / f.name)
        for name in stale:
            (out / name).unlink(missing_ok=True)
        os.replace(staged[-1], out / "report.json")
    except OSError as exc:
        raise InputError(
            f"the outputs could not be moved into place ({exc.strerror or exc}: "
            f"{exc.filename or out}); give another --out"
        ) from None


def replan_run(args, scene, params, wind, limits, load, sensors, bars):
    """The run (validation.replan: with up to --replan K replans), or with
    --replay-dispersion K the replay of a dispersed flight of the first plan."""
    from argparse import Namespace

    from .pipeline import run
    from .replan import replanned, replay_chosen

    progress = bars.plan(params.iterations if args.evaluations is None else None)
    replay = args.replay_dispersion is not None
    if replay and args.replan == 0:  # the first plan, flight K of its dispersions alone
        return dispersions.runner(args, run)(
            scene, args.algorithm, args.seed, params, wind, limits, plan_progress=progress,
            flight_progress=bars.fly(), vehicle=load, sensors=sensors,
        )  # fmt: skip
    run_args = Namespace(**{**vars(args), "replay_dispersion": None})  # the run replayed
    disperse = None  # without --dispersions: no dispersed flights, no dispersion_seed
    if args.dispersions is not None:
        disperse = lambda o, ds: dispersions.disperse(run_args, scene, o, ds)  # noqa: E731
    o = replanned(
        scene, args.algorithm, args.seed, params, wind, limits, replan=args.replan,
        vehicle=load, sensors=sensors, disperse=disperse,
        plan_progress=progress, flight_progress=bars.fly(),
    )  # fmt: skip
    return replay_chosen(args, scene, o, limits) if replay else o


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    prog = f"validate {argv[0]}" if argv[:1] and argv[0] in SUBCOMMANDS else "validate"
    with guarded_streams(prog), signals_raise():
        return _command(argv)


def _command(argv: list[str]) -> int:
    stage = junit_part = None
    bars = None
    staged: list[Path] = []
    done = False  # the outputs are in place
    try:
        if argv and argv[0] in SUBCOMMANDS:  # validate campaign | compare | dossier: <name>_main
            from importlib import import_module

            sub = import_module(SUBCOMMANDS[argv[0]], __package__)
            return getattr(sub, f"{argv[0]}_main")(argv[1:])
        args = _parser().parse_args(argv)
        dispersions.check_arguments(args)
        from psoba.planner import PlanParams, node_count
        from psoba.scene import load_scene

        from . import replan
        from .pipeline import scene_sensors
        from .preflight import require_flight

        scene = load_scene(args.scene)
        try:  # the sensors flown: --sensors, the scene's or standard; an unknown name is refused
            sensors = scene_sensors(scene, args.sensors)
        except InputError as exc:
            raise UsageError(f"--sensors: {exc}") if args.sensors is not None else exc from None
        wind = parse_wind(args.wind) if args.wind else None
        from flightsim.parts import scene_loadout
        from flightsim.vehicles import check_loads

        load = scene_loadout(scene, args.vehicle)  # unknown, or payload over its MTOW: refused
        check_loads(load.spec.name)
        if args.describe:  # what the run would fly: the scene, --wind, --sensors, --vehicle
            from .checks import FlyLimits
            from .preflight import require_flight

            # what a run refuses before planning, refused here too (with its gates file's limits)
            own = FlyLimits.for_vehicle(load.spec)
            if args.gates:
                from .gates import load_gates

                own = load_gates(args.gates).fly_limits(own)
            require_flight(scene, load, own)
            if not args.quiet:
                print(scene_summary(scene, wind, sensors, load))
            return EXIT_OK
        params = PlanParams(
            n_nodes=args.nodes,
            pop=args.pop,
            iterations=args.iterations,
            max_evaluations=args.evaluations,
            constraints=args.constraints,
        )
        node_count(scene, params)  # too many nodes for the route: refused before anything is made
        from .checks import FlyLimits
        from .dossier_provenance import command_line
        from .gates import (
            check_baseline,
            compare_baseline,
            evaluate_gates,
            junit_text,
            load_baseline,
            load_gates,
        )

        gates = load_gates(args.gates) if args.gates else None
        own = FlyLimits.for_vehicle(load.spec)
        limits = gates.fly_limits(own) if gates else own
        if gates:  # [limits] that contradict the scene: refused
            check_gate_limits(args.gates, gates, limits, scene)
        require_flight(scene, load, limits)  # charge, cruise, service ceiling: validation.preflight
        base_probe = {"scene": {"name": scene.name}}
        baseline = load_baseline(args.baseline, base_probe) if args.baseline else None
        tolerances = gates.tolerances if (gates and gates.tolerances) else None
        if tolerances and baseline is None:  # a CI command that lost its --baseline: not green
            raise InputError(
                f"{args.gates}: [baseline] tolerances, but no --baseline report to compare "
                "with; give --baseline REPORT.json or drop the [baseline] table"
            )
        if baseline is not None:  # a metric it cannot be compared on: refused, not left out
            check_baseline(args.baseline, baseline, tolerances)
        out = Path(args.out) if args.out else dispersions.default_out(args, scene.name)
        inputs = input_files(scene, (args.gates, "the gates file"), (args.baseline, "the baseline"))
        check_outputs(args, scene.name, out, inputs)
        if args.junit:
            _probe(Path(args.junit), "--junit")  # a folder that cannot really be written in
        stage = staging(out)
        if not args.quiet:
            print(scene_summary(scene, wind, sensors, load, limits))
        bars = _Bars(not args.quiet)
        outcome = replan_run(args, scene, params, wind, limits, load, sensors, bars)
        bars.close()
        report = outcome.report
        if filled_warning(report["scene"]["nodata_filled"]):
            print(f"validate: {filled_warning(report['scene']['nodata_filled'])}", file=sys.stderr)
        report["provenance"].update(command_line(argv))  # the arguments as given
        ended = outcome.log.duration_s if outcome.log is not None else None
        for g, met in zip(report["wind"]["gusts"], gusts_met(outcome.wind, ended), strict=True):
            g["met"] = met  # the flight met it: it started before the flight ended
        if late := late_gust_warning(outcome.wind, outcome.reference):
            print(f"validate: {late}", file=sys.stderr)
        gate_results = evaluate_gates(report, gates) if gates else []
        if baseline is not None:
            gate_results += compare_baseline(report, baseline, tolerances)
        report["gates"] = [g.as_dict() for g in gate_results]
        # the nominal verdict and the gates decide; the dispersed flights are data a gate bounds,
        # but one that raised in its worker fails the run (docs/design.md, "Dispersions")
        gates_hold = all(g.passed for g in gate_results)
        ok = outcome.verdict == "flyable" and gates_hold and dispersions.dispersions_ok(outcome)
        notes = [replan.dispersed_note(outcome), dispersions.errors_note(outcome)]
        report["exit_code"] = EXIT_OK if ok else EXIT_FAIL
        # ------------------------------------------------------------ write, then move into place
        try:
            if not args.no_recording and outcome.log is not None:
                from .recording import write_recording

                staged.append(write_recording(stage / f"{scene.name}.rrd", outcome))
            from .dossier import run_files
            from .exports import export_note, mission_end, write_exports

            exported = write_exports(stage, outcome)  # a georeferenced scene's mission and maps
            staged += exported
            staged += run_files(stage, outcome, report, args.dossier)  # flight.npz, dossier.html
            rp = stage / "report.json"
            rp.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n", encoding="utf-8")
            staged.append(rp)
        except OSError as exc:
            raise InputError(
                f"the outputs could not be written ({exc.strerror or exc}: "
                f"{exc.filename or out}); free some space or give another --out"
            ) from None
        if args.junit:
            junit = Path(args.junit)
            junit_part = _part(junit)
            checks = list(outcome.checks) + gate_results
            with _writing("--junit", args.junit):
                junit_part.write_text(junit_text(f"validate.{scene.name}", checks), "utf-8")
        raise_if_signalled()  # a signal whose exception a finaliser swallowed: nothing is moved
        with deferred_signals():  # all of it, then a signal that came on the way
            commit_outputs(
                out, staged, stale_outputs(out, scene.name, staged), junit_part, args.junit
            )
            done = True
        shutil.rmtree(stage, ignore_errors=True)
        stage = None
        if not args.quiet:
            print(plan_summary(outcome.plan))
            if (which := getattr(outcome, "dispersion", None)) is not None:  # a replay's own
                print(dispersions.replay_line(which))
            if outcome.log is not None:
                print(flight_summary(outcome.log, outcome.wind, outcome.checks))
            if outcome.robustness is not None:
                print(outcome.robustness.words())
            print("checks")
            print(check_table(outcome.checks))
            if gate_results:
                print("gates")
                print(check_table(gate_results) + dispersions.gate_notes(gate_results))
            if replan.words(outcome):
                print("attempts")
                print(replan.words(outcome))
            print(verdict_line(outcome.verdict, outcome.checks, gates_hold, notes))
            print(
                f"wrote      {out / 'report.json'}"
                + (
                    ""
                    if args.no_recording or outcome.log is None
                    else f", {out / (scene.name + '.rrd')}  (rerun {out / (scene.name + '.rrd')})"
                )
            )
            if exported:
                end = next((f"; mission.plan {mission_end(scene)}" for f in exported
                            if f.name == "mission.plan"), "")  # fmt: skip
                print(f"exported   {', '.join(f.name for f in exported)} in {out}{end}")
                if note := export_note(outcome):
                    print(f"           {note}")
            if args.dossier:
                print(f"dossier    {out / 'dossier.html'}")
        raise_if_signalled()
        return EXIT_OK if ok else EXIT_FAIL
    except InputError as exc:
        print(f"validate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP (validation.process)
        after = "after its outputs were written" if done else "nothing was written"
        print(f"validate: {interrupt_words(exc)}; {after}", file=sys.stderr)
        return interrupt_status(exc)
    finally:
        if bars is not None:
            bars.close()
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if junit_part is not None:
            junit_part.unlink(missing_ok=True)


def main_entry() -> None:
    run_command(main)  # sys.exit(main()); a second signal after a first cannot kill it on the way


if __name__ == "__main__":
    main_entry()
