"""The robustness of a plan over its dispersed flights (``validation.dispersions``): the
flyable probability with its interval, failures, percentiles, margins and the worst flight.

The flyable count k of N, k/N and its 95 % Clopper–Pearson interval
(``scipy.stats.binomtest(k, N).proportion_ci(method="exact")``), the failures per check id,
p50/p95/p99 of every numeric ``flight.*`` metric and the worst flight. ``pNN`` is the value NN %
of the flights do at least as well as, an order statistic on the conservative side: of the N
flights ranked from best to worst by the metric's direction (``validation.gates.DIRECTIONS``), the
k-th, k = ⌈NN/100·N⌉. Where lower is better that is numpy's ``inverted_cdf`` NN-th percentile;
where higher is better its mirror, the k-th largest (the least value NN % of the flights keep);
so at least NN % of the flights truly do as well, and with fewer than 100 flights p99 is the
worst of them. The NN-th of one with no direction is numpy's linear
interpolation. So ``p99.min_terrain_clearance_m`` is a clearance at least 99 % of the flights
keep. The worst flight: a flight that ended early (a crash, a loss of
control, an error) before one that failed a check, before a flyable one; among equals the one
with the smallest margin (:func:`check_margins`), on a tie the next smallest, and so on, then
the lowest index.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .weather_text import turbulence_category

PERCENTILES = (50, 95, 99)
# the fields of a flight's row in report.json's robustness.flights
FLIGHT_ROW_KEYS = (
    "index",
    "seed",
    "conditions",
    "flyable",
    "failed",
    "failed_checks",
    "metrics",
    "margin",
    "critical_check",
    "error",
)


# ------------------------------------------------------------------ judging the flights
# flight checks that say only yes or no (their limit is 0 of a count): no margin
BINARY_CHECKS = ("flight_logged", "crash_or_loss_of_control", "flight_finite")


def check_margins(checks) -> dict[str, float]:
    """Each flight check's margin: how far its value is inside its limit (negative: outside) as
    a fraction of the limit, (value − limit)/|limit| for a minimum and (limit − value)/|limit| for
    a maximum, or in the check's unit when the limit is 0 (the obstacle distances' 0 m); for the
    terrain clearance, of its limit away from the pads (``extra["limit_away_m"]``). Only
    flight checks with a finite value and limit count, not those that say only yes or no
    (``BINARY_CHECKS``)."""
    from .checks import CHECKS

    ids = list(CHECKS)
    flown = set(ids[ids.index("flight_logged") :]) - set(BINARY_CHECKS)
    out = {}
    for c in checks:
        if c.id in flown and math.isfinite(c.value) and math.isfinite(c.limit):
            d = c.value - c.limit if c.kind == "min" else c.limit - c.value
            out[c.id] = d / (abs(c.extra.get("limit_away_m", c.limit)) or 1.0)
    return out


def margin(checks) -> tuple[float | None, str | None]:
    """The flight's smallest margin (:func:`check_margins`) and the check that has it."""
    m = check_margins(checks)
    if not m:
        return None, None
    cid = min(m, key=lambda k: (m[k], k))
    return m[cid], cid


def _rank(row: dict) -> tuple:
    """Worst first: ended early, then failed, then flyable; then the smallest margin, the next
    smallest on a tie (``margins``: the flight's margins in ascending order), …; the index."""
    group = 0 if row.get("terminated") or row.get("error") else 1 if not row["flyable"] else 2
    m = row.get("margins")
    if m is None:
        m = [] if row.get("margin") is None else [row["margin"]]
    return group, tuple(m) if m else (-math.inf,), row["index"]


def _direction(metric: str) -> str | None:
    from psoba.errors import InputError

    from .gates import direction

    try:
        return direction(f"flight.{metric}")
    except InputError:
        return None


def percentiles(rows: list[dict]) -> dict[str, dict[str, float]]:
    """{"p50": {metric: v}, "p95": …, "p99": …} over the flights' numeric metrics (see the module
    docstring for which tail a percentile takes); a metric no flight measured is left out."""
    from .gates import HIGHER, LOWER

    names = sorted({k for r in rows for k in r.get("metrics", {})})
    out: dict[str, dict[str, float]] = {f"p{q}": {} for q in PERCENTILES}
    for name in names:
        v = [r["metrics"][name] for r in rows if r.get("metrics", {}).get(name) is not None]
        v = np.asarray([x for x in v if math.isfinite(x)], dtype=float)
        if not v.size:
            continue
        way = _direction(name)
        for q in PERCENTILES:
            if way == HIGHER:  # the NN % best: at least NN % of the flights are this high
                x = np.sort(v)[v.size - math.ceil(q / 100 * v.size - 1e-9)]
            elif way == LOWER:  # at least NN % are this low
                x = np.percentile(v, q, method="inverted_cdf")
            else:
                x = np.percentile(v, q)
            out[f"p{q}"][name] = float(x)
    return out


def flyable_interval(k: int, n: int) -> tuple[float, float]:
    """The 95 % Clopper–Pearson interval of k flyable in n."""
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    return float(ci.low), float(ci.high)


def robustness(d, rows: list[dict], replay: str | None = None) -> dict[str, Any]:
    """report.json's ``robustness`` of the flights' rows (``validation.dispersions_run``) flown
    under the Dispersion ``d``; ``replay``: the command that reruns a flight, with ``{k}`` for its index."""
    rows = sorted(rows, key=lambda r: r["index"])
    n = len(rows)
    k = sum(bool(r["flyable"]) for r in rows)
    failures: dict[str, int] = {}
    for r in rows:
        for cid in r["failed"]:
            failures[cid] = failures.get(cid, 0) + 1
    worst = min(rows, key=_rank)
    lo, hi = flyable_interval(k, n)
    return {
        "n": n,
        "flyable": k,
        "flyable_probability": k / n,
        "ci95": [lo, hi],
        "ci_method": "Clopper-Pearson",
        "distributions": d.distributions(),
        "failures": dict(sorted(failures.items(), key=lambda kv: (-kv[1], kv[0]))),
        **percentiles(rows),
        "percentiles": "pNN: a value at least NN % of the flights do as well as (an order "
        "statistic: of the N flights ranked best to worst, the k-th, k = ceil(NN/100 N); with "
        "fewer than 100 flights p99 is the worst)",
        "worst": {
            "index": worst["index"],
            "seed": worst["seed"],
            "conditions": worst["conditions"],
            "failed": worst["failed"],
            "verdict": "flyable" if worst["flyable"] else "unflyable",
            "check": worst.get("critical_check"),
            "margin": worst.get("margin"),
            "rule": "ended early, else failed a check, else flyable; then the smallest margin "
            "(how far inside its limit, over |limit|, or in its unit for a limit of 0) on any "
            "flight check, the next "
            "smallest on a tie",
            "replay": replay.format(k=worst["index"]) if replay else None,
        },
        "flights": [{key: r.get(key) for key in FLIGHT_ROW_KEYS} for r in rows],
    }


def conditions_words(c: dict) -> str:
    """A flight's conditions (``Conditions.as_dict()``) in one line for people."""
    wind = (
        f"wind {c['wind_speed_mps']:.1f} m/s from {c['wind_from_deg']:.0f}°"
        if c.get("wind_from_deg") is not None
        else "calm"
    )
    w20 = c.get("turbulence_wind_mps") or 0.0
    turb = (
        f", turbulence W20 {w20:.1f} m/s ({turbulence_category(w20)})"
        if c.get("turbulence")
        else ""
    )
    return (
        f"{wind}{turb}, payload {c['payload_kg']:.2f} kg, charge {100 * c['battery_soc']:.0f} %, "
        f"sensors {c['sensors']}"
    )


def worst_on(block: dict, metric: str) -> dict | None:
    """The flight of a robustness block with the worst value of ``metric`` (the largest where
    lower is better or there is no direction, the least where higher is better), or None."""
    from .gates import HIGHER

    have = [f for f in block["flights"] if (f.get("metrics") or {}).get(metric) is not None]
    if not have:
        return None
    sign = -1.0 if _direction(metric) == HIGHER else 1.0
    return max(have, key=lambda f: (sign * f["metrics"][metric], -f["index"]))


def worst_words(block: dict, metric: str | None = None) -> str:
    """The worst flight of a robustness block in one line (with ``metric``: the flight worst
    on that metric): which, its seed and conditions, what failed (or its smallest margin, or
    its value), and the command that reruns it."""
    w = block["worst"]
    f = {**w, "critical_check": w.get("check")}
    label = "worst flight"
    if metric is not None and (on := worst_on(block, metric)) is not None:
        f, label = on, f"worst flight on {metric}"
    if f["failed"]:
        what = f"failed {', '.join(f['failed'])}"
    elif metric is not None and label != "worst flight":
        what = f"flyable, {metric} {f['metrics'][metric]:.4g}"
    elif f.get("critical_check") and f.get("margin") is not None:
        what = f"flyable, least margin {f['margin']:.3g} on {f['critical_check']}"
    else:
        what = "flyable"
    replay = w.get("replay")
    rerun = ""
    if replay:
        rerun = f"; rerun it: {replay.rsplit(' --replay-dispersion ', 1)[0]} --replay-dispersion {f['index']}"
    return (
        f"{label}: {f['index']} of {block['n']} (seed {f['seed']}): "
        f"{conditions_words(f['conditions'])}; {what}{rerun}"
    )
