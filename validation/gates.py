"""Regression gates for single runs and campaigns: bounds on metrics, comparison with a baseline,
JUnit XML.

A gates file for ``validate`` (TOML) has up to three tables; unknown tables, metrics and keys are
errors:

    [limits]                       # the checks' limits (checks.FlyLimits), e.g.
    max_tilt_deg = 30.0
    max_cross_track_m = 2.0

    [gates]                        # bounds on a report metric (REPORT_METRICS), by its dotted name
    "plan.length_m" = { max = 4500.0 }
    "flight.min_terrain_clearance_m" = { min = 12.0 }
    "robustness.flyable_probability" = { min = 0.9 }          # with validate --dispersions N
    "robustness.p99.min_terrain_clearance_m" = { min = 5.0 }  # kept by 99 % of those flights

    [baseline]                     # tolerances against --baseline REPORT (default: TOLERANCES)
    "plan.cost" = { rel = 0.05 }
    "flight.max_cross_track_m" = { abs = 0.2, rel = 0.5 }

A campaign's gates file (``validation.campaign.gates``) has ``[campaign]`` bounds and
``[baseline]`` tolerances on summary metrics named ``"<algorithm|*>.<metric>"``; both kinds of
file are judged by the functions here.

A failed ``robustness.*`` bound names, in its detail, the worst dispersed flight (for a
percentile, the flight worst on that metric): its index, seed, conditions and the command that
replays it. A replayed flight (``--replay-dispersion K``) has no robustness: those bounds are
left out of its gates.

Which way is better is said once, in :data:`DIRECTIONS`. A baseline metric fails when it got
worse by more than ``abs + rel·|baseline|``; getting better never fails. A metric with no better
side (``EITHER``: a flight's duration, the final iteration) fails when it moved either way by
more than that. A flyable baseline that
turns unflyable always fails. A baseline tolerance on a metric without a direction is an error.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from fnmatch import fnmatchcase
from numbers import Real
from pathlib import Path
from types import SimpleNamespace
from xml.sax.saxutils import escape, quoteattr

from psoba.errors import InputError, is_number, require_numbers

from .checks import CheckResult, FlyLimits
from .directions import DIRECTIONS, EITHER, HIGHER, LOWER  # noqa: F401  (gates.DIRECTIONS: the table)
from .files import read_json, read_toml
from .pipeline import REPORT_FORMAT

# the numeric metrics of report.json a gates file may name
REPORT_METRICS: tuple[str, ...] = (
    "plan.cost",
    "plan.length_m",
    "plan.plan_time_s",
    "plan.final_iteration",
    "plan.nfev",
    "plan.cost_terms.fuel",
    "plan.cost_terms.altitude",
    "plan.cost_terms.collision",
    "plan.cost_terms.manoeuvre",
    "plan.violation",
    "plan.repair_nfev",
    "plan.repair_time_s",
    "flight.duration_s",
    "flight.min_terrain_clearance_m",
    "flight.min_obstacle_clearance_m",
    "flight.max_altitude_amsl_m",
    "flight.max_path_pitch_deg",
    "flight.max_path_turn_deg",
    "flight.max_tilt_deg",
    "flight.max_body_rate_deg_s",
    "flight.max_yaw_rate_deg_s",
    "flight.max_climb_mps",
    "flight.max_descent_mps",
    "flight.max_cross_track_m",
    "flight.rms_cross_track_m",
    "flight.motor_saturation_frac",
    "flight.tilt_limit_frac",
    "flight.thrust_limit_frac",
    "flight.energy_used_Wh",
    "flight.battery_remaining_frac",
    "flight.min_battery_voltage_V",
    "flight.battery_temperature_c",
    "flight.wall_time_s",
    "flight.real_time_factor",
    "flight.navigation.rms_position_error_m",
    "flight.navigation.max_horizontal_error_m",
    "flight.navigation.max_vertical_error_m",
    "flight.navigation.rms_velocity_error_mps",
    "flight.navigation.max_attitude_error_deg",
    "flight.navigation.nees_in_bounds_frac",
    "flight.navigation.nees_mean",
)
# with --dispersions: the flyable probability and the percentiles of the flight metrics
# ("robustness.p99.min_terrain_clearance_m": the clearance 99 % of the dispersed flights keep)
ROBUSTNESS_METRICS: tuple[str, ...] = (
    "robustness.flyable_probability",
    *(
        f"robustness.p{q}.{m.removeprefix('flight.')}"
        for q in (50, 95, 99)
        for m in REPORT_METRICS
        if m.startswith("flight.") and m.count(".") == 1
    ),
)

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

Bounds = tuple[float | None, float | None]  # (min, max)
Tolerance = tuple[float, float]  # (abs, rel)


# ------------------------------------------------------------------ the engine
def direction(name: str) -> str:
    """LOWER, HIGHER or EITHER: which way is better for the metric ``name`` (see DIRECTIONS)."""
    for pattern, way in DIRECTIONS.items():
        if fnmatchcase(name, pattern):
            return way
    raise InputError(
        f"metric {name!r} has no direction in validation.gates.DIRECTIONS; add whether lower or "
        "higher is better there, or bound it with min/max instead of a baseline tolerance"
    )


def _finite(where: str, v: object) -> float:
    """A bound from a gates file: a finite number of either sign; booleans are not numbers."""
    if not is_number(v):
        raise InputError(f"{where}: {v!r} is not a finite number; give a number")
    return float(v)


def parse_bounds(where: str, spec: object) -> Bounds:
    """``{ min = …, max = … }`` (either or both) from a gates file."""
    if not isinstance(spec, dict) or not spec or set(spec) - {"min", "max"}:
        raise InputError(f"{where}: give {{ min = … }} and/or {{ max = … }}")
    lo = _finite(f"{where}.min", spec["min"]) if "min" in spec else None
    hi = _finite(f"{where}.max", spec["max"]) if "max" in spec else None
    if lo is not None and hi is not None and lo > hi:
        raise InputError(f"{where}: min {lo:g} is above max {hi:g}; swap them")
    return lo, hi


def parse_tolerance(where: str, spec: object) -> Tolerance:
    """``{ abs = …, rel = … }`` (either or both, each ≥ 0) from a gates file."""
    if not isinstance(spec, dict) or not spec or set(spec) - {"abs", "rel"}:
        raise InputError(f"{where}: give a tolerance {{ abs = …, rel = … }}")
    tol = SimpleNamespace(abs=spec.get("abs", 0.0), rel=spec.get("rel", 0.0))
    require_numbers(tol, ("abs", "rel"), label=where)
    return float(tol.abs), float(tol.rel)


def value_of(v: object) -> float | None:
    """A metric's value as a float, or None when there is none (missing, not a number, NaN)."""
    if isinstance(v, bool) or not isinstance(v, Real) or math.isnan(v):
        return None
    return float(v)


def _check(name: str, passed: bool, value: float, limit: float, kind: str, detail: str = ""):
    return CheckResult(
        name=name, passed=passed, value=value, limit=limit, unit="", kind=kind, detail=detail
    )


def bound_checks(name: str, value: float | None, bounds: Bounds, missing: str) -> list:
    """A metric against its bounds: one result per bound, or one failure if there is no value."""
    lo, hi = bounds
    if value is None:
        limit, kind = (lo, "min") if lo is not None else (hi, "max")
        return [_check(f"gate {name}", False, math.nan, limit, kind, missing)]
    out = []
    if lo is not None:
        out.append(_check(f"gate {name} ≥ {lo:g}", value >= lo, value, lo, "min"))
    if hi is not None:
        out.append(_check(f"gate {name} ≤ {hi:g}", value <= hi, value, hi, "max"))
    return out


def tolerance_check(
    name: str, new: float | None, old: float | None, tol: Tolerance, better: str, missing: str
) -> CheckResult | None:
    """A metric against its baseline value: fails only if it got worse (``better`` says which
    way is better; EITHER: moved either way) by more than ``abs + rel·|old|``. None when the
    baseline has no value (callers refuse such a baseline first: ``check_baseline``,
    ``validation.campaign.gates.check_campaign_baseline``)."""
    if old is None:
        return None
    if new is None:
        return _check(f"baseline {name}", False, math.nan, old, "max", missing)
    allowed = tol[0] + tol[1] * abs(old)
    if better == EITHER:
        limit = old + allowed if new > old else old - allowed
        kind, passed = ("max" if new > old else "min"), abs(new - old) <= allowed
    elif better == LOWER:
        limit, kind, passed = old + allowed, "max", new <= old + allowed
    else:
        limit, kind, passed = old - allowed, "min", new >= old - allowed
    return _check(f"baseline {name}", passed or new == old, new, limit, kind, f"baseline {old:.6g}")


# ------------------------------------------------------------------ single runs
@dataclass(frozen=True)
class Gates:
    limits: dict[str, float]
    bounds: dict[str, Bounds]
    tolerances: dict[str, Tolerance]

    def fly_limits(self, base: FlyLimits | None = None) -> FlyLimits:
        from dataclasses import replace

        return replace(base or FlyLimits(), **self.limits)


def _known(file: str, table: str, name: str) -> None:
    if name not in REPORT_METRICS and name not in ROBUSTNESS_METRICS:
        raise InputError(
            f'{file}: {table}."{name}": unknown metric; known metrics: {", ".join(REPORT_METRICS)}'
            ", robustness.flyable_probability and robustness.p50|p95|p99.<flight metric>"
        )


def load_gates(path: str | Path) -> Gates:
    """Read and validate a gates file (see the module docstring)."""
    file = str(path)
    data = read_toml(path, "gates file")
    unknown = set(data) - {"limits", "gates", "baseline"}
    if unknown:
        raise InputError(
            f"{file}: unknown table [{sorted(unknown)[0]}]; a gates file has [limits], [gates] and [baseline]"
        )
    for table, value in data.items():
        if not isinstance(value, dict):
            shape = "an array of tables" if isinstance(value, list) else f"{value!r}"
            raise InputError(
                f"{file}: {table} is {shape}, not a table; write it as [{table}] with one "
                "key = value a line under it"
            )
    limits = data.get("limits", {})
    for k in limits:
        if k not in FlyLimits.names():
            raise InputError(
                f"{file}: limits.{k}: unknown limit; known limits: {', '.join(FlyLimits.names())}"
            )
    try:
        FlyLimits(**limits)
    except InputError as exc:
        raise InputError(f"{file}: limits: {exc}") from None
    bounds = {}
    for k, v in data.get("gates", {}).items():
        _known(file, "gates", k)
        bounds[k] = parse_bounds(f'{file}: gates."{k}"', v)
    tolerances = {}
    for k, v in data.get("baseline", {}).items():
        _known(file, "baseline", k)
        try:
            direction(k)
        except InputError as exc:
            raise InputError(f'{file}: baseline."{k}": {exc}') from None
        tolerances[k] = parse_tolerance(f'{file}: baseline."{k}"', v)
    return Gates({k: float(v) for k, v in limits.items()}, bounds, tolerances)


def metric(report: dict, name: str) -> float | None:
    """The value of a dotted metric name in a report, or None."""
    v = report
    for part in name.split("."):
        if not isinstance(v, dict) or part not in v:
            return None
        v = v[part]
    return value_of(v)


def missing_reason(report: dict, name: str) -> str:
    """Why ``report`` holds no value for the metric ``name``, for a gate that fails on it."""
    flight = report.get("flight")
    if name.startswith("flight.") and not isinstance(flight, dict):
        return "the report has no value for this metric: the plan was not flown"
    if name.startswith("flight.navigation.") and not (flight or {}).get("navigation"):
        return (
            "the report has no value for this metric: the flight was flown on the true state "
            "(ideal sensors), with no navigation filter to measure"
        )
    if name == "flight.min_obstacle_clearance_m":
        return (
            "the report has no value for this metric: the scene has no obstacles to measure it from"
        )
    return "the report has no value for this metric: this run did not measure it"


def evaluate_gates(report: dict, gates: Gates) -> list[CheckResult]:
    out = []
    for name, bounds in gates.bounds.items():
        missing = missing_reason(report, name)
        if name.startswith("robustness.") and "dispersion" in report:
            continue  # a replayed dispersed flight: one flight has no robustness to bound
        if name.startswith("robustness."):
            missing = (
                "the report has no robustness, or no flight measured it (run with --dispersions N)"
            )
        out += [
            _worst_named(c, report)
            for c in bound_checks(name, metric(report, name), bounds, missing)
        ]
    return out


def _worst_named(c: CheckResult, report: dict) -> CheckResult:
    """A failed robustness gate says which dispersed flight was the worst, and how to rerun it."""
    block = report.get("robustness")
    if c.passed or not c.name.startswith("gate robustness.") or not block:
        return c
    from dataclasses import replace

    from .dispersions import worst_words

    name = c.name.removeprefix("gate robustness.").split(" ")[0]
    metric = name.split(".", 1)[1] if name.startswith("p") and "." in name else None
    return replace(c, detail=" ".join(filter(None, (c.detail, worst_words(block, metric)))))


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


def check_baseline(
    path: str | Path, base: dict, tolerances: dict[str, Tolerance] | None = None
) -> None:
    """Raise InputError unless the baseline holds a number for every metric compared: every one
    of ``tolerances`` (a gates file's [baseline]) or, with the default :data:`TOLERANCES`, every
    one its run measured (a report holds ``null`` for what its run did not measure: a flight not
    flown, the clearance where there are no obstacles). A metric is never left out unsaid."""
    for name in tolerances or TOLERANCES:
        v: object = base
        why = None
        for i, part in enumerate(name.split(".")):
            if v is None and tolerances is None:
                break  # a section the baseline's run did not measure: "flight": null
            if not isinstance(v, dict):
                held = json.dumps(v)[:40]
                why = f"{'.'.join(name.split('.')[:i])} is {held}, not a section"
                break
            if part not in v:
                why = "the baseline lacks it"
                break
            v = v[part]
        else:
            if value_of(v) is not None or (v is None and tolerances is None):
                continue
            why = f"it holds {json.dumps(v)[:40]}"
        if why is None:
            continue
        fix = "remove its tolerance from the gates file" if tolerances else "regenerate it"
        raise InputError(
            f'{path}: the baseline has no number for "{name}" ({why}); give a baseline report '
            f"that measured it, or {fix}"
        )


def compare_baseline(
    report: dict, base: dict, tolerances: dict[str, Tolerance] | None = None
) -> list[CheckResult]:
    out = []
    if base.get("verdict") == "flyable":
        ok = report["verdict"] == "flyable"
        out.append(_check("baseline verdict still flyable", ok, float(ok), 1.0, "min"))
    for name, tol in (tolerances or TOLERANCES).items():
        c = tolerance_check(
            name,
            metric(report, name),
            metric(base, name),
            tol,
            direction(name),
            "missing in this run",
        )
        if c is not None:
            out.append(c)
    return out


def write_junit(path: str | Path, suite: str, results: list[CheckResult]) -> Path:
    """JUnit XML with one test case per check and gate (:func:`junit_text`), written atomically."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_text(junit_text(suite, results), encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def junit_text(suite: str, results: list[CheckResult]) -> str:
    """JUnit XML with one test case per check and gate."""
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
    return "\n".join(lines) + "\n"
