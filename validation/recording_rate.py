"""The rate of the recording's time series: full rate where a reviewer looks, thinned elsewhere
(``docs/design.md``, "The Rerun recording", rates).

Every ``sim_time`` series of the flight is logged at the log's rate (``FlightConfig.log_hz``)
within ``FULL_RATE_S`` of every moment that matters (:func:`moments`: each check's worst point,
the take-off and the exit, each gust, each GNSS outage's start and end, each crossing of a
check's limit) and wherever a series breaks its limit; elsewhere it is thinned by an
error-bounded simplification (:func:`thin`): the samples kept are those needed for the line
drawn between them to stay within the series' tolerance of every sample of the full series,
with at least one sample every ``FLOOR_S`` and each series' own extremes always kept. The
navigation's 3σ ellipsoids are logged every ``ELLIPSOID_S`` (and at full rate near the moments).
"""

from __future__ import annotations

import math

import numpy as np

FULL_RATE_S = 2.0  # full rate this long either side of every moment, s
FLOOR_S = 1.0  # at least one sample this often, s
# the 3-D entities (the vehicle, its setpoint) are drawn at their latest sample, not along a line
# between samples: at least this often, so that a drawn vehicle is at most speed × 0.1 s behind
POSE_FLOOR_S = 0.1
ELLIPSOID_S = 1.0  # the 3σ ellipsoid's period outside the moments, s
MAX_PASSES = 64  # refinement passes before every sample still out of tolerance is kept


def moments(o) -> list[float]:
    """The flight times (s) around which every series is logged at full rate: each check's
    worst point, the first and last sample, each gust's start and end, each GNSS outage's
    start and end."""
    log = o.log
    t = log.t
    out = [float(t[0]), float(t[-1])]
    out += [float(c.when) for c in o.checks if c.when is not None and math.isfinite(c.when)]
    for g in getattr(o.wind, "gusts", ()) or ():
        out += [g.start_s, g.start_s + 2 * g.rise_s + g.hold_s]
    gnss = getattr(o.sensors, "gnss", None)
    if gnss is not None and gnss.outage_s > 0:
        outage = np.fromiter((gnss.in_outage(float(s)) for s in t), bool, len(t))
        out += [float(s) for s in t[1:][outage[1:] != outage[:-1]]]
    return [m for m in out if t[0] - FULL_RATE_S <= m <= t[-1] + FULL_RATE_S]


def near(t: np.ndarray, times, half_s: float = FULL_RATE_S) -> np.ndarray:
    """Samples of ``t`` within ``half_s`` of any of ``times``."""
    mask = np.zeros(len(t), bool)
    if len(times) == 0 or len(t) == 0:
        return mask
    lo = np.searchsorted(t, np.asarray(times, float) - half_s, side="left")
    hi = np.searchsorted(t, np.asarray(times, float) + half_s, side="right")
    edges = np.zeros(len(t) + 1, int)
    np.add.at(edges, lo, 1)
    np.add.at(edges, hi, -1)
    return np.cumsum(edges[:-1]) > 0


def crossings(t: np.ndarray, values: np.ndarray, limit: float) -> list[float]:
    """The times at which ``values`` cross ``limit`` (either way)."""
    if not math.isfinite(limit) or len(values) < 2:
        return []
    above = values > limit
    return [float(s) for s in t[1:][above[1:] != above[:-1]]]


def _floor(t: np.ndarray, period_s: float = FLOOR_S) -> np.ndarray:
    if len(t) < 2:
        return np.ones(len(t), bool)
    return np.r_[True, np.diff(np.floor((t - t[0]) / period_s)) > 0]


def thin(
    t: np.ndarray, y: np.ndarray, tol, keep: np.ndarray | None = None, floor_s: float = FLOOR_S
) -> np.ndarray:
    """The indices of ``y`` ((K,) or (K, m)) to log: those in ``keep`` (full rate), one every
    ``floor_s`` (``FLOOR_S``; ``POSE_FLOOR_S`` for what is drawn in 3-D), the first, the last and each column's extremes, and enough more that the line
    through them stays within ``tol`` (a number, or one per column) of every sample
    (Douglas–Peucker, all segments refined together in each pass). Rows that are not finite
    are kept with their neighbours."""
    y = np.asarray(y, float)
    y2 = y.reshape(len(y), -1)
    k = len(t)
    if k <= 2:
        return np.arange(k)
    tol = np.broadcast_to(np.asarray(tol, float), (y2.shape[1],))
    kept = _floor(t, floor_s) if keep is None else keep | _floor(t, floor_s)
    kept[[0, -1]] = True
    bad = ~np.isfinite(y2).all(axis=1)
    if bad.any():
        kept |= bad | np.r_[bad[1:], False] | np.r_[False, bad[:-1]]
    if (tol <= 0).any():  # a tolerance of 0: nothing is thinned
        return np.arange(k)
    ok = np.isfinite(y2)
    kept[np.argmin(np.where(ok, y2, np.inf), axis=0)] = True
    kept[np.argmax(np.where(ok, y2, -np.inf), axis=0)] = True
    finite = np.where(ok, y2, 0.0)
    scale = 1.0 / tol
    t_ = t.astype(float)
    cols = [np.ascontiguousarray(finite[:, j]) for j in range(finite.shape[1])]
    live = np.arange(k)  # the samples of the segments not yet within tolerance
    for _ in range(MAX_PASSES):
        idx = np.flatnonzero(kept)
        seg = np.minimum(np.searchsorted(idx, live, side="right") - 1, len(idx) - 2)
        a, b = idx[seg], idx[seg + 1]
        frac = (t_[live] - t_[a]) / (t_[b] - t_[a])
        err = np.zeros(len(live))
        for j, f in enumerate(cols):  # the largest error of any column, in its tolerances
            fa = f[a]
            np.maximum(err, np.abs(f[live] - fa - frac * (f[b] - fa)) * scale[j], out=err)
        err[kept[live]] = 0.0
        out = err > 1.0
        if not out.any():
            break
        starts = np.r_[0, np.flatnonzero(seg[1:] != seg[:-1]) + 1]  # live is sorted
        worst = np.maximum.reduceat(err, starts)[np.cumsum(np.r_[False, seg[1:] != seg[:-1]])]
        cand = np.flatnonzero(out & (err == worst))
        first = np.r_[True, seg[cand][1:] != seg[cand][:-1]]  # the first of each segment
        kept[live[cand[first]]] = True
        split = np.zeros(len(idx), bool)
        split[seg[out]] = True
        live = live[split[seg]]
    else:
        kept[live[out]] = True
    return np.flatnonzero(kept)


def periodic(t: np.ndarray, period_s: float, keep: np.ndarray) -> np.ndarray:
    """The indices of one sample every ``period_s`` and of every sample in ``keep``."""
    if len(t) < 2:
        return np.arange(len(t))
    grid = np.r_[True, np.diff(np.floor((t - t[0]) / period_s)) > 0]
    grid[-1] = True
    return np.flatnonzero(grid | keep)
