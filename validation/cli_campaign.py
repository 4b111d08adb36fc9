"""``validate campaign``: many seeded runs per algorithm, their tables, plots and gates.

    validate campaign --scene paper --runs 100 --workers 2 --no-fly
    validate campaign --scene real_dem --runs 20 --scheduler tcp://host:8786 --gates c.toml
    validate campaign --scene paper --runs 100 --no-fly --budget evaluations   # equal costs

Exit status as for ``validate``: 0 every run finished and every gate holds, 1 a run failed or a
gate did, 2 bad input, 128 + the signal when stopped by Ctrl-C (130), SIGTERM (143) or SIGHUP
(129): the worker processes are stopped and the finished rows are kept as campaign.partial.*.
A complete campaign removes an earlier one's files it does not write itself (campaign.partial.*,
campaign.rrd); an interrupted one leaves the earlier complete campaign beside its partial files.
The outputs are checked writable before any run starts; ``--workers`` is capped at the number of
runs.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import sys
from pathlib import Path

from psoba.errors import InputError
from psoba.optim import ALGORITHMS

from .campaign.outputs import PLOTS
from .cli import EXIT_FAIL, EXIT_OK
from .cli_args import Either, Parser, UsageError, add_replan, parse_wind, seed_arg, whole_arg
from .cli_text import check_table
from .files import check_name, check_output_folder, stage_name, staging
from .process import Interrupted, deferred_signals, interrupt_status, interrupt_words
from .weather_text import describe_wind


def campaign_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="validate campaign",
        description="Many seeded runs per algorithm: the paper's tables with flight.",
    )
    p.add_argument("--scene", required=True, metavar="NAME|FILE.toml")
    p.add_argument(
        "--algorithms",
        default=",".join(ALGORITHMS),
        metavar="A,B,…",
        help=f"comma-separated, of {', '.join(ALGORITHMS)} (default all)",
    )
    p.add_argument(
        "--runs",
        type=whole_arg("--runs"),
        default=100,
        metavar="N",
        help="runs per algorithm (default 100)",
    )
    p.add_argument(
        "--seed",
        type=seed_arg,
        default=2024,
        help="root seed: runs use SeedSequence(seed).spawn(runs) (default 2024)",
    )
    p.add_argument("--wind", action="append", metavar="SPEC", help="as for validate (repeatable)")
    p.add_argument(
        "--sensors", metavar="PROFILE", help="as for validate, for every flight"
    ).refuses_empty = True  # refused with the known profiles (pipeline.scene_sensors)
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        metavar="K",
        help="local worker processes (default: the number of cores; never more than the runs)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask scheduler, e.g. tcp://host:8786 (needs the dask extra)",
    )
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default runs/campaign-<scene>-<seed>)"
    )
    p.add_argument(
        "--fly",
        action=Either,
        default=True,
        help="fly every plan (default) or plan only",
    )
    p.add_argument("--pop", type=int, default=100, metavar="N")
    p.add_argument("--iterations", type=int, default=50, metavar="N")
    p.add_argument(
        "--budget",
        choices=("iterations", "evaluations"),
        default="iterations",
        help="give every algorithm --iterations (default, the paper's) or --evaluations",
    )
    p.add_argument(
        "--evaluations",
        type=int,
        metavar="N",
        help="with --budget evaluations: evaluated paths per run (default pop·(iterations + 1), "
        "what --iterations costs BA and PSO)",
    )
    p.add_argument("--nodes", type=int, default=None, metavar="N", help="as for validate")
    p.add_argument(
        "--dispersions",
        type=whole_arg("--dispersions"),
        default=0,
        metavar="N",
        help="fly every plan N more times under drawn conditions (as validate --dispersions); "
        "the summary gives each algorithm's flyable probability with its interval",
    )
    p.add_argument(
        "--constraints", default="hard", choices=("soft", "hard"), help="as for validate"
    )
    add_replan(p)  # --replan K, as for validate (the paper's Tables: --constraints soft --replan 0)
    p.add_argument(
        "--gates",
        metavar="FILE",
        help="campaign gates (TOML): [campaign] bounds, [baseline] tolerances",
    )
    p.add_argument(
        "--baseline", metavar="CAMPAIGN", help="an earlier campaign.json to compare with"
    )
    p.add_argument(
        "--recording", action="store_true", help="also write campaign.rrd with every planned path"
    )
    p.add_argument("--quiet", action="store_true")
    return p


def _progress(total: int, enabled: bool, stage: Path):
    """A tqdm bar on a terminal, and the progress callback that moves it. The callback also keeps
    ``<stage>/progress`` (``done/total runs finished, F failed``) for whoever watches the run."""
    bar = None
    if enabled and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=total, desc="campaign", unit="run", file=sys.stderr)

    def progress(done, total, failures):
        if bar is not None:
            bar.update(1)
            bar.set_postfix(failed=failures)
        with contextlib.suppress(OSError):
            tmp = stage / ".progress"
            tmp.write_text(f"{done}/{total} runs finished, {failures} failed\n")
            os.replace(tmp, stage / "progress")

    return bar, progress


def campaign_outputs(scene_name: str) -> tuple[list[str], list[str]]:
    """The files a campaign may write in its folder, and the paths it writes on the way."""
    names = [
        "campaign.json",
        "campaign.csv",
        "campaign.partial.json",
        "campaign.partial.csv",
        *PLOTS,
        "campaign.rrd",
    ]
    stage = stage_name()
    return names, [f"{stage}/{n}" for n in (*names, "progress", ".progress")]


def stale_files(scene_name: str, written: list[Path]) -> list[str]:
    """The campaign files a complete campaign that wrote ``written`` removes from its folder: an
    earlier campaign's it did not write (an interrupted one's campaign.partial.json and .csv, a
    campaign.rrd when this one records none)."""
    names = {f.name for f in written}
    return [n for n in campaign_outputs(scene_name)[0] if n not in names]


def _workers(args, tasks: int) -> int:
    """The local worker count: --workers (default one per core), at most one per run; a count
    above the cores is said in one line on stderr."""
    from .campaign.run import core_count, worker_count

    n = worker_count(args.workers, tasks)
    cores = core_count()
    if args.workers is not None and args.workers > cores:
        print(
            f"validate campaign: warning: --workers {args.workers} is more than the {cores} "
            f"core(s) here; using {n} process(es), which share them",
            file=sys.stderr,
        )
    return n


def campaign_main(argv: list[str]) -> int:
    """``validate campaign``: see --help. Exit codes as for validate."""
    from psoba.planner import PlanParams, node_count
    from psoba.scene import load_scene

    from . import campaign

    args = campaign_parser().parse_args(argv)
    scene = load_scene(args.scene)
    node_count(
        scene,
        PlanParams(
            n_nodes=args.nodes,
            pop=args.pop,
            iterations=args.iterations,
            max_evaluations=args.evaluations,
            constraints=args.constraints,
        ),
    )  # validate early
    if not args.fly and (args.wind or args.sensors is not None):
        given = "--wind" if args.wind else "--sensors"
        raise UsageError(f"{given} is for flights; drop it, or drop --no-fly to fly every plan")
    wind = parse_wind(args.wind) if args.wind else None
    from .pipeline import scene_sensors

    try:  # every flight's sensors: an unknown profile is refused before any run starts
        scene_sensors(scene, args.sensors)
    except InputError as exc:
        raise UsageError(f"--sensors: {exc}") if args.sensors is not None else exc from None
    from flightsim.parts import scene_loadout

    from .checks import FlyLimits
    from .preflight import require_ceiling, require_flight

    load = scene_loadout(scene)  # the scene's vehicle: as every run would refuse it
    own = FlyLimits.for_vehicle(load.spec)
    if args.fly:  # its charge, cruise and service ceiling
        require_flight(scene, load, own)
    else:  # a plan to an end above the service ceiling is no plan for it either
        require_ceiling(scene, own, load.spec.name)
    algs = tuple(a.strip().lower() for a in args.algorithms.split(",") if a.strip())
    spec = campaign.CampaignSpec(
        args.scene,
        algs,
        args.runs,
        args.seed,
        args.fly,
        wind,
        args.pop,
        args.iterations,
        args.nodes,
        args.budget,
        args.evaluations,
        dispersions=args.dispersions,
        sensors=args.sensors,
        constraints=args.constraints,
        replan=args.replan if args.fly else 0,
    )
    gates = campaign.load_campaign_gates(args.gates) if args.gates else None
    if gates is not None:  # what this campaign cannot measure: refused before its runs
        from .campaign.gates import check_campaign_gates

        check_campaign_gates(
            str(args.gates), gates, algs, spec.fly, args.dispersions, bool(args.baseline)
        )
    baseline = (
        campaign.load_campaign_baseline(args.baseline, args.scene, gates, algs)
        if args.baseline
        else None
    )
    out = Path(args.out) if args.out else Path("runs") / f"campaign-{scene.name}-{args.seed}"
    check_name(scene.name, "the scene name", 'set name = "…" in the scene file')
    check_output_folder(out, *campaign_outputs(scene.name))
    n_tasks = len(spec.tasks())
    workers = None
    if args.scheduler:
        describe = f"dask {args.scheduler}"
    else:
        workers = _workers(args, n_tasks)
        describe = f"{workers} local process(es)"
    stage = staging(out)
    try:
        executor, close = campaign.make_executor(workers, args.scheduler)
        bar, progress = _progress(n_tasks, not args.quiet, stage)
        try:
            result = campaign.run_campaign(spec, executor, describe, progress)
        finally:
            if bar is not None:
                bar.close()
            close()
        data = result.as_json()
        results = campaign.evaluate_campaign_gates(result.summary, gates, baseline) if gates else []
        data["gates"] = [r.as_dict() for r in results]
        failed_runs = sum(r["status"] != "ok" for r in result.rows)
        # the campaign's figures are data; what passes or fails is said by the gates (and runs that errored)
        ok = all(r.passed for r in results) and failed_runs == 0
        try:
            staged = campaign.write_outputs(stage, result, data, args.recording)
            with deferred_signals():
                for f in staged:  # campaign.json first: the moves are quick and not interrupted
                    os.replace(f, out / f.name)
                if not result.interrupted:  # an earlier campaign's files left beside it go
                    for name in stale_files(scene.name, staged):
                        (out / name).unlink(missing_ok=True)
        except OSError as exc:
            raise InputError(
                f"the campaign's outputs could not be written ({exc.strerror or exc}: "
                f"{exc.filename or out}); free some space or give another --out"
            ) from None
        if not args.quiet:
            weather = describe_wind(scene.wind if wind is None else wind)
            print(
                f"{scene.name}: {args.runs} run(s) × {len(algs)} algorithm(s), {spec.describe_budget()}, {'plan and fly' if spec.fly else 'plan only'}"
                f"{f' (wind: {weather})' if spec.fly else ''}, seeds SeedSequence({args.seed}).spawn({args.runs}), "
                f"{describe}, {result.wall_s:.1f} s, {failed_runs} failed run(s)"
                + (f", {args.dispersions} dispersed flight(s) per plan" if args.dispersions else "")
            )
            print(campaign.summary_table(result.summary, scene.name, spec.fly))
            for r in result.rows:
                if r["status"] != "ok":
                    print(
                        f"  failed: {r['algorithm']} run {r['run']} (seed {r['seed']}): {r['error']}"
                    )
            if results:
                print("gates")
                print(check_table(results))
            print("wrote      " + ", ".join(str(out / f.name) for f in staged))
        if result.interrupted:
            stop = Interrupted(result.signum or signal.SIGINT)
            print(
                f"validate campaign: {interrupt_words(stop)}; the finished runs are in "
                + str(out / staged[0].name),
                file=sys.stderr,
            )
            return interrupt_status(stop)
        return EXIT_OK if ok else EXIT_FAIL
    finally:
        shutil.rmtree(stage, ignore_errors=True)
