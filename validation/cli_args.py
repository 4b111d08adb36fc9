"""The ``validate`` command's arguments: the parser, the ranges of its numbers, ``--wind``."""

from __future__ import annotations

import argparse
import math

from psoba.errors import InputError
from psoba.optim import ALGORITHMS

from . import dispersions_cli as dispersions


class UsageError(InputError):
    """Bad command-line usage."""


class Parser(argparse.ArgumentParser):
    """argparse's parser with one-line errors; an empty value ("") is refused for every option
    and argument (each names a file, a folder or a name, where an empty one is no choice)."""

    def error(self, message: str):  # one line, exit 2, through main()
        raise UsageError(f"{message} (see '{self.prog} --help')")

    def parse_known_args(self, args=None, namespace=None):
        ns, extra = super().parse_known_args(args, namespace)
        for action in self._actions:
            value = getattr(ns, action.dest, None)
            own = getattr(action, "refuses_empty", False)  # its own check names the choices
            if not own and "" in (value if isinstance(value, list) else [value]):
                flag = "/".join(action.option_strings) or action.metavar or action.dest
                give = action.metavar or "a value"
                self.error(f"argument {flag}: an empty value (''); give {give}")
        return ns, extra


class Either(argparse.BooleanOptionalAction):
    """``--X`` / ``--no-X``: the two refuse each other (the last of them would win silently)."""

    def __call__(self, parser, namespace, values, option_string=None):
        seen = f"_given_{self.dest}"
        earlier = getattr(namespace, seen, None)
        if earlier is not None and earlier != option_string:
            parser.error(f"argument {option_string}: not allowed with argument {earlier}")
        setattr(namespace, seen, option_string)
        super().__call__(parser, namespace, values, option_string)


# The range of every numeric flag (low, high, what to give): checked when the flag is read.
# --pop, --iterations and --nodes are PlanParams' (psoba.planner.PLAN_RANGES, with its memory and
# evaluation budgets); the numbers of --wind are the scene's (psoba.scene.RANGES, "wind.*").
FLAG_RANGES: dict[str, tuple[int, int, str]] = {
    # 32 bits, like the per-run seeds a campaign draws from its root seed
    "--seed": (0, 2**32 - 1, "a seed from {low} to {high}"),
    "--runs": (1, 10_000, "at least one run per algorithm and at most {high}"),
    "--dispersions": (1, 10_000, "at least one dispersed flight and at most {high}"),
    "--replay-dispersion": (0, 9_999, "a flight of the run's --dispersions N, 0 to N-1"),
    "--replan": (0, 20, "0 (no replanning) to {high} replans"),
}


def whole_arg(flag: str):
    """An argparse type: a whole number within ``FLAG_RANGES[flag]``."""
    low, high, what = FLAG_RANGES[flag]
    give = what.format(low=low, high=high)

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not low <= v <= high:
            size = "negative" if v < 0 else "too small" if v < low else "too large"
            raise argparse.ArgumentTypeError(f"{v} is {size}; give {give}")
        return v

    return parse


seed_arg = whole_arg("--seed")


def _parser() -> argparse.ArgumentParser:
    p = Parser(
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
        choices=list(ALGORITHMS),
        help="planner (default psoba)",
    )
    p.add_argument(
        "--seed",
        type=seed_arg,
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
        help="weather instead of the scene's, repeatable (steady= and turbulence= once each): calm | steady=E,N[,U] (m/s) | turbulence=SEV[,W20] "
        "(0 none, 1-7 on; W20 the wind at 20 ft in m/s, which sets sigma_w = 0.1 W20) | gust=START,MAG,E,N[,U[,RISE,HOLD]] (s, m/s, direction, s)",
    )
    p.add_argument(
        "--vehicle",
        metavar="NAME",
        help="the vehicle flown instead of the scene's (f450, m300class), with the scene's "
        "battery charge; with the scene's payload if NAME is the scene's own vehicle, else none",
    )
    p.add_argument(
        "--sensors",
        metavar="PROFILE",
        help="sensors flown instead of the scene's: ideal (the true state), standard, rtk, degraded",
    ).refuses_empty = True  # pipeline.scene_sensors: an unknown profile, with the known ones
    p.add_argument(
        "--gates",
        metavar="FILE",
        help="gates file (TOML): limits, metric bounds, baseline tolerances",
    )
    p.add_argument("--baseline", metavar="REPORT", help="an earlier report.json to compare with")
    p.add_argument("--junit", metavar="FILE", help="also write the checks and gates as JUnit XML")
    p.add_argument("--no-recording", action="store_true", help="do not write the Rerun recording")
    p.add_argument("--dossier", action="store_true", help="also write dossier.html")
    p.add_argument(
        "--pop", type=int, default=100, metavar="N", help="population (default 100, the paper's)"
    )
    budget = p.add_mutually_exclusive_group()  # --iterations N | --evaluations N
    budget.add_argument(
        "--iterations",
        type=int,
        default=50,
        metavar="N",
        help="optimiser iterations (default 50, the paper's)",
    )
    budget.add_argument(
        "--evaluations",
        type=int,
        metavar="N",
        help="budget of N evaluated paths instead of --iterations (to compare algorithms at equal cost)",
    )
    p.add_argument(
        "--nodes",
        type=int,
        default=None,
        metavar="N",
        help="path nodes n (default 50, the paper's, or the most a mission too short for 50 allows)",
    )
    p.add_argument(
        "--constraints",
        default="hard",
        choices=("soft", "hard"),
        help="hard (default): feasibility rules, obstacles kept 1 m away, repair of what still "
        "breaks a limit; soft: the paper's graded penalties",
    )
    add_replan(p)
    p.add_argument(
        "--describe",
        action="store_true",
        help="only describe the scene, with the --wind and --sensors given (a bad --wind or --vehicle refused as in a run); plan and fly nothing",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    dispersions.add_arguments(p)  # --dispersions, --replay-dispersion, --workers, --scheduler
    return p


def add_replan(p) -> None:
    """``--replan K``, for ``validate`` and ``validate campaign``."""
    p.add_argument(
        "--replan",
        type=whole_arg("--replan"),
        default=3,
        metavar="K",
        help="when the flight (or a dispersed one) fails a check the plan can act on, change the "
        "plan's margins, limits, speed or weights and plan again from the best, up to K times "
        "(default 3; 0: off)",
    )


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

    given: set[str] = set()
    if "calm" in specs and (others := [x for x in specs if x != "calm"]):  # calm contradicts them
        raise UsageError(
            f"--wind calm given with --wind {others[0]}: calm is no wind at all; give one or the "
            "other (--wind steady=…, turbulence=…, gust=… already start from calm air)"
        )
    for spec in specs:
        key, _, val = spec.partition("=")
        if key in ("steady", "turbulence") and key in given:  # two of them contradict
            raise UsageError(
                f"--wind {key}= given twice ({spec!r} after another); give one {key}= option"
            )
        given.add(key)
        if key == "calm" and not val:
            continue
        if key == "steady":
            v = nums(val, 2, 3, key)
            steady = (v[0], v[1], v[2] if len(v) > 2 else 0.0)
        elif key == "turbulence":
            v = nums(val, 1, 2, key)
            if v[0] != int(v[0]):
                raise UsageError(f"--wind turbulence={val}: the severity is a whole number 0-7")
            turb = int(v[0])  # W20 10 m/s by default; none for severity 0 (no turbulence)
            w20 = v[1] if len(v) > 1 else (10.0 if turb else 0.0)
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
    try:
        return Wind(steady, turb, w20, tuple(gusts))
    except InputError as exc:  # a number out of its range (psoba.scene.RANGES)
        raise UsageError(f"--wind: {exc}") from None


def check_gate_limits(file: str, gates, limits, scene) -> None:
    """A gates file's ``[limits]`` that contradict the scene, refused before planning (an
    InputError): a ceiling of 0, or a minimum clearance at or above the ceiling (no flight can
    pass both)."""
    given = gates.limits
    ceiling = scene.airspace.ceiling_agl_m if limits.ceiling_agl_m is None else limits.ceiling_agl_m
    clearance = (
        scene.airspace.min_clearance_m if limits.min_clearance_m is None else limits.min_clearance_m
    )
    if "ceiling_agl_m" in given and not ceiling > 0:
        raise InputError(
            f"{file}: [limits] ceiling_agl_m = {ceiling:g}: no flight is below it; give a ceiling "
            "above the minimum clearance (a scene's is from above 0 to 10000 m)"
        )
    if clearance >= ceiling:
        which = [k for k in ("min_clearance_m", "ceiling_agl_m") if k in given]
        raise InputError(
            f"{file}: [limits] {' and '.join(which)}: a minimum clearance of {clearance:g} m at or "
            f"above the ceiling of {ceiling:g} m above ground leaves no height to fly at; give a "
            "clearance below the ceiling"
        )
