"""The ``validate`` command.

``validate --scene NAME|FILE.toml`` loads a scene and prints what it holds (the terrain's extent
and elevations, its obstacles and airspace, what stands on the straight line from start to goal),
then plans a path and says whether its smoothed curve is feasible. Exit status: 0 success, 1 a check or gate failed, 2 bad input or usage (one line on stderr,
no traceback).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

from psoba.errors import InputError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(InputError):
    """Bad command-line usage."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, through main()
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="validate",
        description="Plan a police-drone path over terrain and prove it flyable.",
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
    p.add_argument("--no-plan", action="store_true", help="only describe the scene")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v} is negative; give a seed ≥ 0")
    return v


def _fmt_km(m: float) -> str:
    return f"{m / 1000:.2f} km" if m >= 1000 else f"{m:.1f} m"


def scene_summary(scene) -> str:
    """A short, honest description of a scene, for people."""
    from psoba.scene import survey_straight_line

    t = scene.terrain
    lo, hi = t.elevation_range_m
    ny, nx = t.shape
    import numpy as np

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
        f"terrain    {t.source}: {_fmt_km(t.width_m)} × {_fmt_km(t.depth_m)}, {nx} × {ny} nodes at "
        f"{t.dx_m:.1f} × {t.dy_m:.1f} m",
        f"elevation  {lo:.1f} to {hi:.1f} m (relief {hi - lo:.1f} m), steepest slope {max_slope:.0f}°",
        f"nodata     {t.filled_cells} nodes filled by interpolation"
        if t.filled_cells
        else "nodata     none",
        f"start      ({m.start_m[0]:.1f}, {m.start_m[1]:.1f}) m, ground {m.start_m[2] - m.start_agl_m:.1f} m, "
        f"{m.start_agl_m:g} m above it",
        f"goal       ({m.goal_m[0]:.1f}, {m.goal_m[1]:.1f}) m, ground {m.goal_m[2] - m.goal_agl_m:.1f} m, "
        f"{m.goal_agl_m:g} m above it",
        f"airspace   ceiling {ceiling}, minimum clearance {air.min_clearance_m:g} m",
        f"obstacles  {len(scene.buildings)} building(s), {len(scene.no_fly)} no-fly zone(s), "
        f"{len(scene.threats)} threat source(s)",
        f"direct     {_fmt_km(line.length_m)} straight line ({_fmt_km(line.horizontal_m)} horizontal, "
        f"{line.climb_m:+.1f} m): {100 * line.under_terrain_frac:.0f} % of it under the terrain "
        f"(up to {line.max_depth_m:.1f} m deep), {line.in_buildings_m:.1f} m through buildings, "
        f"{line.in_no_fly_m:.1f} m through no-fly zones, {line.in_threats_m:.1f} m inside threat radii",
    ]
    return "\n".join(r for r in rows if r is not None)


def plan_summary(p) -> str:
    """The plan in a few lines, for people."""
    t = p.terms_smoothed
    rows = [
        f"plan       {p.algorithm.upper()}, seed {p.seed}, population {p.params.pop}, {p.iterations} iterations, "
        f"{p.params.n_nodes} nodes: {p.nfev} evaluations in {p.plan_time_s:.2f} s, best last improved at iteration {p.final_iteration}",
        f"cost       {p.cost:.4f} (fuel {t['fuel']:.3f}, altitude {t['altitude']:.3f}, collision {t['collision']:.3f}, "
        f"manoeuvre {t['manoeuvre']:.3f})",
        f"path       {_fmt_km(p.length_m)} smoothed, max turn {p.max_turn_deg:.1f}° (limit {p.params.cost.max_turn_deg:g}°), "
        f"max pitch {p.max_pitch_deg:.1f}° (limit {p.params.cost.max_pitch_deg:g}°)",
        f"verdict    {'feasible' if p.feasible else 'NOT feasible'}: {p.message}",
    ]
    return "\n".join(rows)


def _progress(total: int, quiet: bool, desc: str):
    """A tqdm bar on a terminal; nothing when not a TTY or when quiet."""
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="it", leave=False, file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
        from psoba.scene import load_scene

        scene = load_scene(args.scene)
        if not args.quiet:
            print(scene_summary(scene))
        if args.no_plan:
            return EXIT_OK
        from psoba.planner import PlanParams, plan

        params = PlanParams(n_nodes=args.nodes, pop=args.pop, iterations=args.iterations)
        bar = _progress(params.iterations, args.quiet, f"planning ({args.algorithm.upper()})")
        try:
            result = plan(
                scene,
                args.algorithm,
                params,
                rng=args.seed,
                callback=(lambda i, f: bar.update(1)) if bar else None,
            )
        finally:
            if bar is not None:
                bar.close()
        if not args.quiet:
            print(plan_summary(result))
        return EXIT_OK if result.feasible else EXIT_FAIL
    except InputError as exc:
        print(f"validate: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("validate: interrupted", file=sys.stderr)
        return 130


def main_entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    main_entry()
