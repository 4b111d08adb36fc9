"""Regression gates: limits on report metrics, comparison with a baseline report, JUnit XML.

A gates file (TOML) has up to three tables; unknown tables, metrics and keys are errors:

    [limits]                       # the checks' limits (checks.FlyLimits), e.g.
    max_tilt_deg = 30.0
    max_cross_track_m = 2.0

    [gates]                        # bounds on any numeric report metric, by its dotted name
    "plan.length_m" = { max = 4500.0 }
    "flight.min_terrain_clearance_m" = { min = 12.0 }

    [baseline]                     # tolerances against --baseline REPORT (default: TOLERANCES)
    "plan.cost" = { rel = 0.05 }
    "flight.max_cross_track_m" = { abs = 0.2, rel = 0.5 }

A baseline metric fails when it got worse by more than ``abs + rel·|baseline|`` (the direction
of "worse" is the metric's: more cost, less clearance); getting better never fails. A flyable
baseline that turns unflyable always fails.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from psoba.errors import InputError

from .checks import CheckResult, FlyLimits
from .files import read_json, read_toml
from .pipeline import REPORT_FORMAT

# numeric report metrics and which way is better
METRICS: dict[str, str] = {
    "plan.cost": "lower",
    "plan.length_m": "lower",
    "plan.plan_time_s": "lower",
    "plan.final_iteration": "lower",
    "plan.nfev": "lower",
    "plan.cost_terms.fuel": "lower",
    "plan.cost_terms.altitude": "lower",
    "plan.cost_terms.collision": "lower",
    "plan.cost_terms.manoeuvre": "lower",
    "flight.duration_s": "lower",
    "flight.min_terrain_clearance_m": "higher",
    "flight.min_obstacle_clearance_m": "higher",
    "flight.max_path_pitch_deg": "lower",
    "flight.max_path_turn_deg": "lower",
    "flight.max_tilt_deg": "lower",
    "flight.max_body_rate_deg_s": "lower",
    "flight.max_climb_mps": "lower",
    "flight.max_descent_mps": "lower",
    "flight.max_cross_track_m": "lower",
    "flight.rms_cross_track_m": "lower",
    "flight.motor_saturation_frac": "lower",
    "flight.tilt_limit_frac": "lower",
    "flight.wall_time_s": "lower",
    "flight.real_time_factor": "higher",
}

# tolerances used with --baseline when the gates file gives none (machine-dependent times are left out)
TOLERANCES: dict[str, tuple[float, float]] = {
    "plan.cost": (1e-6, 0.02),
    "plan.length_m": (1.0, 0.02),
    "flight.min_terrain_clearance_m": (0.5, 0.05),
    "flight.min_obstacle_clearance_m": (0.5, 0.05),
    "flight.max_path_pitch_deg": (1.0, 0.0),
    "flight.max_path_turn_deg": (2.0, 0.0),
    "flight.max_tilt_deg": (1.0, 0.05),
    "flight.max_cross_track_m": (0.1, 0.2),
    "flight.motor_saturation_frac": (0.005, 0.0),
}


@dataclass(frozen=True)
class Gates:
    limits: dict[str, float]
    bounds: dict[str, tuple[float | None, float | None]]
    tolerances: dict[str, tuple[float, float]]

    def fly_limits(self, base: FlyLimits | None = None) -> FlyLimits:
        from dataclasses import replace

        return replace(base or FlyLimits(), **self.limits)


def _number(file, where, v):
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{file}: {where}: {v!r} is not a finite number; give a number")
    return float(v)


def load_gates(path: str | Path) -> Gates:
    """Read and validate a gates file (see the module docstring)."""
    file = str(path)
    data = read_toml(path, "gates file")
    unknown = set(data) - {"limits", "gates", "baseline"}
    if unknown:
        raise InputError(
            f"{file}: unknown table [{sorted(unknown)[0]}]; a gates file has [limits], [gates] and [baseline]"
        )
    limits = {}
    for k, v in data.get("limits", {}).items():
        if k not in FlyLimits.names():
            raise InputError(
                f"{file}: limits.{k}: unknown limit; known limits: {', '.join(FlyLimits.names())}"
            )
        limits[k] = _number(file, f"limits.{k}", v)
    try:
        FlyLimits(**limits)
    except InputError as exc:
        raise InputError(f"{file}: limits: {exc}") from None
    bounds = {}
    for k, v in data.get("gates", {}).items():
        if k not in METRICS:
            raise InputError(
                f'{file}: gates."{k}": unknown metric; known metrics: {", ".join(METRICS)}'
            )
        if not isinstance(v, dict) or not v or set(v) - {"min", "max"}:
            raise InputError(f'{file}: gates."{k}": give {{ min = … }} and/or {{ max = … }}')
        lo = _number(file, f"gates.{k}.min", v["min"]) if "min" in v else None
        hi = _number(file, f"gates.{k}.max", v["max"]) if "max" in v else None
        if lo is not None and hi is not None and lo > hi:
            raise InputError(f'{file}: gates."{k}": min {lo} is above max {hi}; swap them')
        bounds[k] = (lo, hi)
    tolerances = {}
    for k, v in data.get("baseline", {}).items():
        if k not in METRICS:
            raise InputError(
                f'{file}: baseline."{k}": unknown metric; known metrics: {", ".join(METRICS)}'
            )
        if not isinstance(v, dict) or not v or set(v) - {"abs", "rel"}:
            raise InputError(f'{file}: baseline."{k}": give a tolerance {{ abs = …, rel = … }}')
        a = _number(file, f"baseline.{k}.abs", v.get("abs", 0.0))
        r = _number(file, f"baseline.{k}.rel", v.get("rel", 0.0))
        if a < 0 or r < 0:
            raise InputError(f'{file}: baseline."{k}": tolerances must be ≥ 0')
        tolerances[k] = (a, r)
    return Gates(limits, bounds, tolerances)


def metric(report: dict, name: str) -> float | None:
    v = report
    for part in name.split("."):
        if not isinstance(v, dict) or part not in v:
            return None
        v = v[part]
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def evaluate_gates(report: dict, gates: Gates) -> list[CheckResult]:
    out = []
    for name, (lo, hi) in gates.bounds.items():
        v = metric(report, name)
        if v is None:
            out.append(
                CheckResult(
                    f"gate {name}",
                    False,
                    math.nan,
                    lo if lo is not None else hi,
                    "",
                    "min" if lo is not None else "max",
                    detail="the report has no value for this metric (no flight?)",
                )
            )
            continue
        if lo is not None:
            out.append(CheckResult(f"gate {name} ≥ {lo:g}", v >= lo, v, lo, "", "min"))
        if hi is not None:
            out.append(CheckResult(f"gate {name} ≤ {hi:g}", v <= hi, v, hi, "", "max"))
    return out


def load_baseline(path: str | Path, report: dict) -> dict:
    base = read_json(
        path, "baseline report", "validate (its report.json)", ("format", "scene"), REPORT_FORMAT
    )
    name = base["scene"].get("name") if isinstance(base["scene"], dict) else None
    if name != report["scene"]["name"]:
        raise InputError(
            f"{path}: the baseline is of scene {name!r}, this run of {report['scene']['name']!r}; "
            "give a baseline of the same scene"
        )
    return base


def compare_baseline(
    report: dict, base: dict, tolerances: dict[str, tuple[float, float]] | None = None
) -> list[CheckResult]:
    out = []
    if base.get("verdict") == "flyable":
        out.append(
            CheckResult(
                "baseline verdict still flyable",
                report["verdict"] == "flyable",
                float(report["verdict"] == "flyable"),
                1.0,
                "",
                "min",
            )
        )
    for name, (a, r) in (tolerances or TOLERANCES).items():
        old, new = metric(base, name), metric(report, name)
        if old is None:
            continue
        if new is None:
            out.append(
                CheckResult(
                    f"baseline {name}",
                    False,
                    math.nan,
                    old,
                    "",
                    "max",
                    detail="missing in this run",
                )
            )
            continue
        tol = a + r * abs(old)
        if METRICS[name] == "lower":
            out.append(
                CheckResult(
                    f"baseline {name}",
                    new <= old + tol,
                    new,
                    old + tol,
                    "",
                    "max",
                    detail=f"baseline {old:.6g}",
                )
            )
        else:
            out.append(
                CheckResult(
                    f"baseline {name}",
                    new >= old - tol,
                    new,
                    old - tol,
                    "",
                    "min",
                    detail=f"baseline {old:.6g}",
                )
            )
    return out


def write_junit(path: str | Path, suite: str, results: list[CheckResult]) -> Path:
    """JUnit XML with one test case per check and gate, written atomically."""
    path = Path(path)
    failures = sum(not c.passed for c in results)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<testsuites><testsuite name={quoteattr(suite)} tests="{len(results)}" failures="{failures}" errors="0">',
    ]
    for c in results:
        lines.append(f"  <testcase classname={quoteattr(suite)} name={quoteattr(c.name)}>")
        if not c.passed:
            msg = f"{c.name}: {c.value:.6g} {c.unit} against limit {c.limit:.6g} ({c.kind})"
            where = f" at {tuple(round(v, 1) for v in c.where)}" if c.where else ""
            when = f", t = {c.when:.2f} s" if c.when is not None else ""
            lines.append(
                f"    <failure message={quoteattr(msg)}>{escape(msg + where + when + ' ' + c.detail)}</failure>"
            )
        lines.append("  </testcase>")
    lines.append("</testsuite></testsuites>")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
