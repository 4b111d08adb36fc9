"""A campaign's gates: ``[campaign]`` bounds and ``[baseline]`` tolerances on summary metrics.

    [campaign]
    "psoba.flyable_rate" = { min = 0.99 }
    "*.failure_rate" = { max = 0.0 }
    [baseline]                         # against --baseline CAMPAIGN (an earlier campaign.json)
    "*.mean_cost" = { rel = 0.05 }

A key is ``"<algorithm|*>.<summary metric>"`` (``*``: every algorithm of the campaign). They are
judged by the engine of :mod:`validation.gates`, with its one table of directions. A baseline
campaign without a number for a compared metric of an algorithm (it did not run the algorithm,
did not measure the metric, or holds NaN there) is refused with an InputError naming both, as a
single run's baseline is (:func:`validation.gates.check_baseline`): a tolerance is never dropped
unsaid.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from psoba.errors import InputError
from psoba.optim import ALGORITHMS

from ..checks import CheckResult
from ..files import read_json, read_toml
from ..gates import (
    Bounds,
    Tolerance,
    bound_checks,
    direction,
    parse_bounds,
    parse_tolerance,
    tolerance_check,
    value_of,
)
from .outputs import CAMPAIGN_FORMAT, runs_not_finished, runs_planned
from .stats import SUMMARY_METRICS

Key = tuple[str, str]  # (algorithm or "*", summary metric)


@dataclass(frozen=True)
class CampaignGates:
    bounds: dict[Key, Bounds]
    tolerances: dict[Key, Tolerance]


def metric_direction(alg: str, metric: str) -> str:
    """Which way is better for a summary metric: a mean ("mean_X") goes its runs' X's way."""
    return direction(f"{alg}.{metric.removeprefix('mean_')}")


def _key(file: str, table: str, key: str) -> Key:
    alg, _, metric = key.partition(".")
    if alg != "*" and alg not in ALGORITHMS:
        raise InputError(
            f'{file}: {table}."{key}": unknown algorithm {alg!r}; use one of {", ".join(ALGORITHMS)} or *'
        )
    if metric not in SUMMARY_METRICS:
        raise InputError(
            f'{file}: {table}."{key}": unknown metric {metric!r}; known: {", ".join(SUMMARY_METRICS)}'
        )
    return alg, metric


def load_campaign_gates(path) -> CampaignGates:
    """Read and validate a campaign gates file (see the module docstring)."""
    file = str(path)
    data = read_toml(path, "gates file")
    if set(data) - {"campaign", "baseline"}:
        raise InputError(
            f"{file}: unknown table [{sorted(set(data) - {'campaign', 'baseline'})[0]}]; a campaign gates file has [campaign] and [baseline]"
        )
    bounds = {}
    for key, spec in data.get("campaign", {}).items():
        bounds[_key(file, "campaign", key)] = parse_bounds(f'{file}: campaign."{key}"', spec)
    tolerances = {}
    for key, spec in data.get("baseline", {}).items():
        alg, metric = _key(file, "baseline", key)
        try:
            metric_direction(alg, metric)
        except InputError as exc:
            raise InputError(f'{file}: baseline."{key}": {exc}') from None
        tolerances[(alg, metric)] = parse_tolerance(f'{file}: baseline."{key}"', spec)
    return CampaignGates(bounds, tolerances)


def _value(summary: dict, alg: str, metric: str) -> float | None:
    return value_of(summary["algorithms"].get(alg, {}).get(metric))


def evaluate_campaign_gates(
    summary: dict, gates: CampaignGates, baseline: dict | None
) -> list[CheckResult]:
    """The bounds on this campaign's summary, and its tolerances against the baseline
    campaign's (when one is given)."""
    res = []
    algs = list(summary["algorithms"])
    for (alg, metric), bounds in gates.bounds.items():
        for a in algs if alg == "*" else [alg]:
            missing = "no value in this campaign (not run, plan only, or every run failed?)"
            res += bound_checks(f"{a}.{metric}", _value(summary, a, metric), bounds, missing)
    if baseline is not None:
        check_campaign_baseline(None, baseline, gates, algs)
        for (alg, metric), tol in gates.tolerances.items():
            for a in algs if alg == "*" else [alg]:
                c = tolerance_check(
                    f"{a}.{metric}",
                    _value(summary, a, metric),
                    _value(baseline["summary"], a, metric),
                    tol,
                    metric_direction(a, metric),
                    "missing in this campaign",
                )
                if c is not None:  # never None: the baseline holds every value compared
                    res.append(c)
    return res


def check_campaign_baseline(path: object, base: dict, gates: CampaignGates, algorithms) -> None:
    """Raise InputError unless the baseline campaign ``base`` holds a number for every metric of
    every algorithm a tolerance of ``gates`` compares (``*``: each of ``algorithms``); ``path``
    (or None) begins the message."""
    have = base["summary"]["algorithms"]
    for alg, metric in gates.tolerances:
        for a in algorithms if alg == "*" else [alg]:
            if not isinstance(have.get(a), dict):
                why = f"it did not run {a.upper()}"
            elif metric not in have[a]:
                why = f"its {a.upper()} has no {metric}: not measured there"
            elif _value(base["summary"], a, metric) is None:
                why = f"it holds {json.dumps(have[a][metric])[:40]}"
            else:
                continue
            raise InputError(
                f"{f'{path}: ' if path else ''}"
                f'the baseline campaign has no number for "{a}.{metric}" ({why}); give '
                "a baseline campaign that measured it, or remove its tolerance from the gates file"
            )


def load_campaign_baseline(
    path, scene_name: str, gates: CampaignGates | None = None, algorithms=()
) -> dict:
    """Read a baseline campaign (its campaign.json) of the scene ``scene_name``; with ``gates``,
    refuse it unless it holds every value their tolerances compare for ``algorithms``. An
    interrupted campaign (a campaign.partial.json) is refused: its figures are of some runs."""
    base = read_json(
        path,
        "baseline campaign",
        "validate campaign (its campaign.json)",
        ("format", "spec", "summary"),
        CAMPAIGN_FORMAT,
    )
    if base.get("interrupted"):
        left = runs_not_finished(base)
        raise InputError(
            f"{path}: the baseline campaign was interrupted"
            + (f" ({left} of its {runs_planned(base)} runs not finished)" if left else "")
            + "; give a complete campaign's campaign.json"
        )
    if not isinstance(base["spec"], dict):
        raise InputError(
            f"{path}: the baseline campaign has no spec; give a campaign.json written by validate campaign"
        )
    if base["spec"].get("scene") != scene_name:
        raise InputError(
            f"{path}: the baseline campaign is of scene {base['spec'].get('scene')!r}, this one of {scene_name!r}"
        )
    if not isinstance(base["summary"], dict) or not isinstance(
        base["summary"].get("algorithms"), dict
    ):
        raise InputError(
            f"{path}: the baseline campaign has no summary of its algorithms; give a campaign.json written by validate campaign"
        )
    if gates is not None:
        check_campaign_baseline(path, base, gates, algorithms)
    return base


# the summary metrics only flights give (flyable_probability: only dispersed flights)
# (the least clearances are the planned curve's in a plan-only campaign: not among them)
FLOWN_ROW = ("flyable", "flyable_first", "attempts", "max_cross_track_m", "max_tilt_deg",
             "motor_saturation_frac", "flight_time_s")  # fmt: skip
FLOWN = {"flyable_rate", "flyable_first_rate", "flyable_probability"} | {
    f"mean_{m}" for m in FLOWN_ROW
}


def check_campaign_gates(
    file: str, gates: CampaignGates, algs, fly: bool, dispersions, baseline: bool
) -> None:
    """InputError, before any run, for a gate this campaign cannot measure: on an algorithm it
    does not run, on a flight metric when it only plans, on the dispersed flights' probability
    without ``--dispersions``; or for ``[baseline]`` tolerances without a baseline to compare."""
    for table, keys in (("campaign", gates.bounds), ("baseline", gates.tolerances)):
        for alg, metric in keys:
            key = f'{file}: {table}."{alg}.{metric}"'
            if alg != "*" and alg not in algs:
                raise InputError(
                    f"{key}: {alg} is not among this campaign's algorithms "
                    f"({', '.join(algs)}); run it (--algorithms) or drop the gate"
                )
            if metric in FLOWN and not fly:
                raise InputError(
                    f"{key}: a flight's metric, and this campaign only plans (--no-fly); "
                    "fly it or drop the gate"
                )
            if metric == "flyable_probability" and not dispersions:
                raise InputError(
                    f"{key}: the dispersed flights' probability, and this campaign flies none; "
                    "give --dispersions N or drop the gate"
                )
    if gates.tolerances and not baseline:
        raise InputError(
            f"{file}: [baseline] tolerances, but no --baseline campaign to compare with; "
            "give --baseline CAMPAIGN.json or drop the [baseline] table"
        )
