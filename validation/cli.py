"""The ``validate`` command: plan, fly, judge, record — and gate.

    validate --scene real_dem
    validate --scene my.toml --algorithm ba --seed 7 --wind turbulence=3,15 --gates ci.toml \\
             --baseline runs/main/report.json --junit junit.xml --out runs/pr

Writes ``DIR/report.json`` and ``DIR/<scene>.rrd`` (default DIR: ``runs/<scene>-<algorithm>-<seed>``).
Everything is written in a hidden staging folder inside DIR and moved into place only when the
run is complete: a failed or interrupted run leaves nothing that looks finished.

Exit status: 0 flyable and every gate holds; 1 a check or gate failed; 2 bad input or usage (one
line on stderr, no traceback); 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from psoba.errors import InputError

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(InputError):
    """Bad command-line usage."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, through main()
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v} is negative; give a seed ≥ 0")
    return v


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="validate",
        description="Plan a police-drone path over terrain and prove it flyable in JSBSim.",
    )
    p.add_argument(
        "--scene",
        required=True,
        metavar="NAME|FILE.toml",
        help="built-in scene (paper, real_dem) or a scene file",
    )
    p.add_argument(
        "--algorithm",
        default="psoba",
        type=str.lower,
        choices=["psoba", "ba", "deba", "pso"],
        help="planner (default psoba)",
    )
    p.add_argument(
        "--seed",
        type=_seed,
        default=1,
        help="random seed (default 1); the same seed gives the same result",
    )
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default runs/<scene>-<algorithm>-<seed>)"
    )
    p.add_argument(
        "--wind",
        action="append",
        metavar="SPEC",
        help="weather instead of the scene's, repeatable: calm | steady=E,N[,U] (m/s) | turbulence=SEV[,W20] "
        "(Milspec severity 0-7, wind at 20 ft in m/s) | gust=START,MAG,E,N[,U[,RISE,HOLD]] (s, m/s, direction, s)",
    )
    p.add_argument(
        "--gates",
        metavar="FILE",
        help="gates file (TOML): limits, metric bounds, baseline tolerances",
    )
    p.add_argument("--baseline", metavar="REPORT", help="an earlier report.json to compare with")
    p.add_argument("--junit", metavar="FILE", help="also write the checks and gates as JUnit XML")
    p.add_argument("--no-recording", action="store_true", help="do not write the Rerun recording")
    p.add_argument(
        "--pop", type=int, default=100, metavar="N", help="population (default 100, the paper's)"
    )
    p.add_argument(
        "--iterations",
        type=int,
        default=50,
        metavar="N",
        help="optimiser iterations (default 50, the paper's)",
    )
    p.add_argument(
        "--nodes", type=int, default=50, metavar="N", help="path nodes n (default 50, the paper's)"
    )
    p.add_argument(
        "--describe", action="store_true", help="only describe the scene; plan and fly nothing"
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def parse_wind(specs: list[str]):
    """A Wind from --wind specs (see --help)."""
    from psoba.scene import Gust, Wind

    steady, turb, w20, gusts = (0.0, 0.0, 0.0), 0, 0.0, []

    def nums(text, lo, hi, what):
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError:
            raise UsageError(f"--wind {what}={text}: not numbers; see 'validate --help'") from None
        if not lo <= len(vals) <= hi or not all(math.isfinite(v) for v in vals):
            raise UsageError(
                f"--wind {what}={text}: give {lo} to {hi} finite numbers; see 'validate --help'"
            )
        return vals

    for spec in specs:
        key, _, val = spec.partition("=")
        if key == "calm" and not val:
            continue
        if key == "steady":
            v = nums(val, 2, 3, key)
            steady = (v[0], v[1], v[2] if len(v) > 2 else 0.0)
        elif key == "turbulence":
            v = nums(val, 1, 2, key)
            if v[0] != int(v[0]):
                raise UsageError(f"--wind turbulence={val}: the severity is a whole number 0-7")
            turb, w20 = int(v[0]), (v[1] if len(v) > 1 else 10.0)
        elif key == "gust":
            v = nums(val, 4, 7, key)
            d = (v[2], v[3], v[4] if len(v) > 4 else 0.0)
            gusts.append(
                Gust(
                    start_s=v[0],
                    rise_s=v[5] if len(v) > 5 else 1.0,
                    hold_s=v[6] if len(v) > 6 else 2.0,
                    magnitude_mps=v[1],
                    direction=d,
                )
            )
        else:
            raise UsageError(
                f"--wind {spec!r}: unknown; give calm, steady=…, turbulence=… or gust=… (see 'validate --help')"
            )
    return Wind(steady, turb, w20, tuple(gusts))


def _fmt_km(m: float) -> str:
    return f"{m / 1000:.2f} km" if m >= 1000 else f"{m:.1f} m"


def scene_summary(scene) -> str:
    """A short, honest description of a scene, for people."""
    import numpy as np

    from psoba.scene import survey_straight_line

    t = scene.terrain
    lo, hi = t.elevation_range_m
    ny, nx = t.shape
    xs = np.linspace(t.bounds[0], t.bounds[2], nx)
    ys = np.linspace(t.bounds[1], t.bounds[3], ny)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    max_slope = math.degrees(float(t.slope(grid).max()))
    line = survey_straight_line(scene)
    m = scene.mission
    air = scene.airspace
    ceiling = "none" if math.isinf(air.ceiling_agl_m) else f"{air.ceiling_agl_m:g} m above ground"
    rows = [
        f"scene      {scene.name}  ({scene.path})",
        f"           {scene.description}" if scene.description else None,
        f"terrain    {t.source}: {_fmt_km(t.width_m)} × {_fmt_km(t.depth_m)}, {nx} × {ny} nodes at {t.dx_m:.1f} × {t.dy_m:.1f} m",
        f"elevation  {lo:.1f} to {hi:.1f} m (relief {hi - lo:.1f} m), steepest slope {max_slope:.0f}°",
        f"nodata     {t.filled_cells} nodes filled by interpolation"
        if t.filled_cells
        else "nodata     none",
        f"start      ({m.start_m[0]:.1f}, {m.start_m[1]:.1f}) m, ground {m.start_m[2] - m.start_agl_m:.1f} m, {m.start_agl_m:g} m above it",
        f"goal       ({m.goal_m[0]:.1f}, {m.goal_m[1]:.1f}) m, ground {m.goal_m[2] - m.goal_agl_m:.1f} m, {m.goal_agl_m:g} m above it",
        f"airspace   ceiling {ceiling}, minimum clearance {air.min_clearance_m:g} m, cruise {m.cruise_speed_mps:g} m/s",
        f"obstacles  {len(scene.buildings)} building(s), {len(scene.no_fly)} no-fly zone(s), {len(scene.threats)} threat source(s)",
        f"direct     {_fmt_km(line.length_m)} straight line ({_fmt_km(line.horizontal_m)} horizontal, {line.climb_m:+.1f} m): "
        f"{100 * line.under_terrain_frac:.0f} % of it under the terrain (up to {line.max_depth_m:.1f} m deep), "
        f"{line.in_buildings_m:.1f} m through buildings, {line.in_no_fly_m:.1f} m through no-fly zones, "
        f"{line.in_threats_m:.1f} m inside threat radii",
    ]
    return "\n".join(r for r in rows if r is not None)


def plan_summary(p) -> str:
    t = p.terms_smoothed
    return "\n".join(
        [
            f"plan       {p.algorithm.upper()}, seed {p.seed}, population {p.params.pop}, {p.iterations} iterations, "
            f"{p.params.n_nodes} nodes: {p.nfev} evaluations in {p.plan_time_s:.2f} s, best last improved at iteration {p.final_iteration}",
            f"cost       {p.cost:.4f} (fuel {t['fuel']:.3f}, altitude {t['altitude']:.3f}, collision {t['collision']:.3f}, manoeuvre {t['manoeuvre']:.3f})",
            f"path       {_fmt_km(p.length_m)} smoothed, max turn {p.max_turn_deg:.1f}°, max pitch {p.max_pitch_deg:.1f}°, "
            f"{'feasible' if p.feasible else 'NOT feasible'}: {p.message}",
        ]
    )


def check_table(results) -> str:
    rows = []
    for c in results:
        mark = "ok  " if c.passed else "FAIL"
        op = {"max": "≤", "min": "≥"}.get(c.kind, "=")
        where = (
            f"  at ({c.where[0]:.0f}, {c.where[1]:.0f}, {c.where[2]:.0f})"
            if (c.where and not c.passed)
            else ""
        )
        when = f" t={c.when:.1f}s" if (c.when is not None and not c.passed) else ""
        rows.append(
            f"  {mark} {c.name:38s} {c.value:10.3f} {op} {c.limit:<9.4g} {c.unit}{where}{when}"
        )
    return "\n".join(rows)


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


def _staging(out: Path) -> Path:
    try:
        out.mkdir(parents=True, exist_ok=True)
        stage = out / f".validate-{os.getpid()}"
        stage.mkdir(exist_ok=True)
        (stage / ".probe").write_text("")
        (stage / ".probe").unlink()
    except OSError as exc:
        raise InputError(
            f"output folder {out} is not writable ({exc.strerror}); give another --out"
        ) from None
    return stage


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    stage = None
    bars = None
    try:
        if argv and argv[0] == "campaign":
            return campaign_main(argv[1:])
        args = _parser().parse_args(argv)
        from psoba.planner import PlanParams
        from psoba.scene import load_scene

        scene = load_scene(args.scene)
        if args.describe:
            if not args.quiet:
                print(scene_summary(scene))
            return EXIT_OK
        params = PlanParams(n_nodes=args.nodes, pop=args.pop, iterations=args.iterations)
        wind = parse_wind(args.wind) if args.wind else None
        from .gates import compare_baseline, evaluate_gates, load_baseline, load_gates, write_junit
        from .pipeline import run

        gates = load_gates(args.gates) if args.gates else None
        limits = gates.fly_limits() if gates else None
        base_probe = {"scene": {"name": scene.name}}
        baseline = load_baseline(args.baseline, base_probe) if args.baseline else None
        out = (
            Path(args.out)
            if args.out
            else Path("runs") / f"{scene.name}-{args.algorithm}-{args.seed}"
        )
        stage = _staging(out)
        if args.junit:
            jdir = Path(args.junit).resolve().parent
            if not jdir.is_dir() or not os.access(jdir, os.W_OK):
                raise InputError(
                    f"--junit {args.junit}: its folder {jdir} does not exist or is not writable; give another path"
                )
        if not args.quiet:
            print(scene_summary(scene))
        bars = _Bars(not args.quiet)
        outcome = run(
            scene,
            args.algorithm,
            args.seed,
            params,
            wind,
            limits,
            plan_progress=bars.plan(params.iterations),
            flight_progress=bars.fly(),
        )
        bars.close()
        report = outcome.report
        gate_results = evaluate_gates(report, gates) if gates else []
        if baseline is not None:
            gate_results += compare_baseline(
                report, baseline, gates.tolerances if (gates and gates.tolerances) else None
            )
        report["gates"] = [g.as_dict() for g in gate_results]
        ok = outcome.verdict == "flyable" and all(g.passed for g in gate_results)
        report["exit_code"] = EXIT_OK if ok else EXIT_FAIL
        # ------------------------------------------------------------ write, then move into place
        staged = []
        if not args.no_recording and outcome.log is not None:
            from .recording import write_recording

            staged.append(write_recording(stage / f"{scene.name}.rrd", outcome))
        rp = stage / "report.json"
        rp.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        staged.append(rp)
        if args.junit:
            write_junit(args.junit, f"validate.{scene.name}", list(outcome.checks) + gate_results)
        for f in staged:
            os.replace(f, out / f.name)
        shutil.rmtree(stage, ignore_errors=True)
        stage = None
        if not args.quiet:
            print(plan_summary(outcome.plan))
            if outcome.log is not None:
                lg = outcome.log
                print(
                    f"flight     {lg.status.value}: {lg.message}; {lg.duration_s:.1f} s flown in {lg.wall_time_s:.1f} s "
                    f"({lg.duration_s / max(lg.wall_time_s, 1e-9):.0f}× real time), wind: "
                    f"{'calm' if outcome.wind.calm else outcome.wind}"
                )
            print("checks")
            print(check_table(outcome.checks))
            if gate_results:
                print("gates")
                print(check_table(gate_results))
            print(
                f"verdict    {outcome.verdict.upper()}{'' if ok or outcome.verdict != 'flyable' else ', but a gate failed'}"
            )
            print(
                f"wrote      {out / 'report.json'}"
                + (
                    ""
                    if args.no_recording or outcome.log is None
                    else f", {out / (scene.name + '.rrd')}  (rerun {out / (scene.name + '.rrd')})"
                )
            )
        return EXIT_OK if ok else EXIT_FAIL
    except InputError as exc:
        print(f"validate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("validate: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if bars is not None:
            bars.close()
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)


def _campaign_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="validate campaign",
        description="Many seeded runs per algorithm: the paper's tables with flight.",
    )
    p.add_argument("--scene", required=True, metavar="NAME|FILE.toml")
    p.add_argument(
        "--algorithms",
        default="ba,deba,pso,psoba",
        metavar="A,B,…",
        help="comma-separated (default ba,deba,pso,psoba)",
    )
    p.add_argument(
        "--runs", type=int, default=100, metavar="N", help="runs per algorithm (default 100)"
    )
    p.add_argument(
        "--seed",
        type=_seed,
        default=2024,
        help="root seed: runs use SeedSequence(seed).spawn(runs) (default 2024)",
    )
    p.add_argument("--wind", action="append", metavar="SPEC", help="as for validate (repeatable)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        metavar="K",
        help="local worker processes (default: the number of cores)",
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
        action=argparse.BooleanOptionalAction,
        default=True,
        help="fly every plan (default) or plan only",
    )
    p.add_argument("--pop", type=int, default=100, metavar="N")
    p.add_argument("--iterations", type=int, default=50, metavar="N")
    p.add_argument("--nodes", type=int, default=50, metavar="N")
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


def campaign_main(argv: list[str]) -> int:
    """``validate campaign``: see --help. Exit codes as for validate."""
    from .campaign import (
        CampaignSpec,
        evaluate_campaign_gates,
        load_campaign_baseline,
        load_campaign_gates,
        make_executor,
        run_campaign,
        summary_table,
        write_csv,
        write_paths_recording,
        write_plots,
    )

    args = _campaign_parser().parse_args(argv)
    from psoba.planner import PlanParams
    from psoba.scene import load_scene

    scene = load_scene(args.scene)
    PlanParams(n_nodes=args.nodes, pop=args.pop, iterations=args.iterations)  # validate early
    wind = parse_wind(args.wind) if args.wind else None
    algs = tuple(a.strip().lower() for a in args.algorithms.split(",") if a.strip())
    spec = CampaignSpec(
        args.scene,
        algs,
        args.runs,
        args.seed,
        args.fly,
        wind,
        args.pop,
        args.iterations,
        args.nodes,
    )
    gates = load_campaign_gates(args.gates) if args.gates else None
    baseline = load_campaign_baseline(args.baseline, args.scene) if args.baseline else None
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: give at least 1")
    out = Path(args.out) if args.out else Path("runs") / f"campaign-{scene.name}-{args.seed}"
    stage = _staging(out)
    try:
        executor, close = make_executor(args.workers, args.scheduler)
        describe = (
            f"dask {args.scheduler}"
            if args.scheduler
            else f"{args.workers or os.cpu_count()} local process(es)"
        )
        bar = None
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=len(spec.tasks()), desc="campaign", unit="run", file=sys.stderr)

        def progress(done, total, failures):
            if bar is not None:
                bar.update(1)
                bar.set_postfix(failed=failures)

        try:
            result = run_campaign(spec, executor, describe, progress)
        finally:
            if bar is not None:
                bar.close()
            close()
        data = result.as_json()
        results = evaluate_campaign_gates(result.summary, gates, baseline) if gates else []
        data["gates"] = [r.as_dict() for r in results]
        failed_runs = sum(r["status"] != "ok" for r in result.rows)
        # the campaign's figures are data; what passes or fails is said by the gates (and runs that errored)
        ok = all(r.passed for r in results) and failed_runs == 0
        suffix = ".partial" if result.interrupted else ""
        staged = []
        jp = stage / f"campaign{suffix}.json"
        jp.write_text(json.dumps(data, indent=1, default=float) + "\n", encoding="utf-8")
        staged.append(jp)
        cp = stage / f"campaign{suffix}.csv"
        write_csv(cp, result.rows)
        staged.append(cp)
        if not result.interrupted:
            staged += write_plots(stage, result)
            if args.recording:
                write_paths_recording(stage / "campaign.rrd", result)
                staged.append(stage / "campaign.rrd")
        for f in staged:
            os.replace(f, out / f.name)
        if not args.quiet:
            print(
                f"{scene.name}: {args.runs} run(s) × {len(algs)} algorithm(s), {'plan and fly' if spec.fly else 'plan only'}, "
                f"seeds SeedSequence({args.seed}).spawn({args.runs}), {describe}, {result.wall_s:.1f} s, {failed_runs} failed run(s)"
            )
            print(summary_table(result.summary, scene.name, spec.fly))
            for r in result.rows:
                if r["status"] != "ok":
                    print(
                        f"  failed: {r['algorithm']} run {r['run']} (seed {r['seed']}): {r['error']}"
                    )
            if results:
                print("gates")
                print(check_table(results))
            print(
                f"wrote      {out / jp.name}, {out / cp.name}"
                + ("" if result.interrupted else ", convergence.png, fitness.png, clearance.png")
            )
        if result.interrupted:
            print(
                "validate campaign: interrupted; the finished runs are in " + str(out / jp.name),
                file=sys.stderr,
            )
            return EXIT_INTERRUPTED
        return EXIT_OK if ok else EXIT_FAIL
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def main_entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    main_entry()
