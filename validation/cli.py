"""The ``validate`` command.

``validate --scene NAME|FILE.toml`` loads a scene and prints what it holds: the terrain's extent
and elevations, its obstacles and airspace, and what stands on the straight line from start to
goal. Exit status: 0 success, 1 a check or gate failed, 2 bad input or usage (one line on stderr,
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
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
        from psoba.scene import load_scene

        scene = load_scene(args.scene)
        if not args.quiet:
            print(scene_summary(scene))
        return EXIT_OK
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
