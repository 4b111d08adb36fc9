"""The timing of a rounded path under speed limits (``flightsim.trajectory.timed_reference``).

u is the path parameter (the polyline's arc length; the rounded curve Q(u) has |Q'| = 1 except
inside a blend). Flown at a steady u̇, the curve's acceleration is Q''·u̇² and its jerk Q'''·u̇³.

1. Caps on u̇ at the nodes of a grid of ``spacing_m`` (5 cm): |Q'|·u̇ ≤ cruise; the part of
   Q''·u̇² across Q' ≤ the lateral limit and the part along it ≤ half the acceleration limit;
   Q'_z·u̇ within the climb and descent rates; the heading rate ≤ the yaw rate; |Q'''|·u̇³ ≤ the
   jerk limit. Where the curve bends, the acceleration is capped so that 3·|Q''|·u̇·ü (the jerk
   of speeding up in a turn) stays within a quarter of the jerk limit.
2. A speed profile: the largest u̇ under the caps with |ü| ≤ the acceleration cap, at rest at
   both ends (the forward–backward pass, as cumulative minima); constant acceleration within a
   cell, so that u(t) is piecewise quadratic, exactly.
3. A jerk limit: u(t) is averaged over the last T = 2·a_max / j_max (a box filter, exact, from
   the integral of u(t)): the averaged acceleration is the average of the acceleration, and its
   jerk (a(t) − a(t − T)) / T ≤ 2·a_max / T = j_max. The average at a point mixes the speeds
   flown up to T before and after it: each node first takes the least cap of that stretch.
4. Verification: the positions are sampled every ``dt_s`` and differentiated
   (:func:`sampled_motion`); wherever a limit is exceeded by more than ``VERIFY_TOL``, the caps
   of the stretch of path that sample depends on are lowered (speed by the ratio, acceleration
   by its square) and 2–4 rerun; past ``MAX_PASSES`` the whole profile is slowed down.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from .path import RoundedPath
    from .trajectory import SpeedLimits

VERIFY_TOL = 2e-3  # the verification's tolerance on every limit, relative
MAX_PASSES = 20  # passes of the verification before the reference is slowed down as a whole
VERTICAL_H = 1e-3  # a tangent with less horizontal component than this is vertical (yaw held)
MOVING_MPS = 0.1  # below this speed the acceleration is not split into tangential and lateral
MAX_GRID = 200_000  # cells of the speed profile's grid at most


def sampled_motion(pos: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """Speed, climb rate, tangential and lateral acceleration and jerk of sampled positions.

    Central finite differences of the (M ≥ 5, 3) positions ``dt`` apart, on samples 2 … M − 3:
    ``speed``, ``climb`` (vertical speed), ``accel`` (|tangential|; |total| below 0.1 m/s, where
    the direction of travel is noise), ``lateral`` (|normal|) and ``jerk`` (|vector|).
    """
    p = np.asarray(pos, dtype=float)
    v = (p[3:-1] - p[1:-3]) / (2.0 * dt)
    a = (p[3:-1] - 2.0 * p[2:-2] + p[1:-3]) / dt**2
    j = (p[4:] - 2.0 * p[3:-1] + 2.0 * p[1:-3] - p[:-4]) / (2.0 * dt**3)
    speed = np.linalg.norm(v, axis=1)
    moving = speed >= MOVING_MPS
    unit = v / np.maximum(speed, 1e-300)[:, None]
    along = np.einsum("ij,ij->i", a, unit)
    lateral = np.linalg.norm(a - along[:, None] * unit, axis=1)
    return {
        "speed": speed,
        "climb": v[:, 2],
        "accel": np.where(moving, np.abs(along), np.linalg.norm(a, axis=1)),
        "lateral": np.where(moving, lateral, 0.0),
        "jerk": np.linalg.norm(j, axis=1),
    }


def slowdown(m: dict[str, np.ndarray], lim: SpeedLimits) -> np.ndarray:
    """Per sample, the factor on the speed that would bring it within every limit (≥ 1: none).

    Speeds scale with the factor, accelerations with its square; the jerk is taken as scaling
    with the square too (the filter's part of it does), which errs on the safe side.
    """
    with np.errstate(divide="ignore", over="ignore"):  # inf: no limit reached
        f = lim.cruise_mps / m["speed"]
        f = np.minimum(f, np.where(m["climb"] > 0, lim.climb_mps / m["climb"], np.inf))
        f = np.minimum(f, np.where(m["climb"] < 0, lim.descent_mps / -m["climb"], np.inf))
        f = np.minimum(f, np.sqrt(lim.accel_mps2 / m["accel"]))
        f = np.minimum(f, np.sqrt(lim.lateral_accel_mps2 / m["lateral"]))
        return np.minimum(f, np.sqrt(lim.jerk_mps3 / m["jerk"]))


class Profile:
    """The speed profile on a uniform grid ``u`` with caps on the speed (nodes) and the
    acceleration (cells): constant acceleration in each cell, at rest at both ends."""

    def __init__(self, u: np.ndarray, cap: np.ndarray, accel: np.ndarray) -> None:
        h = u[1] - u[0]
        c2 = cap**2
        c2[0] = c2[-1] = 0.0
        step = 2.0 * accel * h
        fwd = np.concatenate([[0.0], np.cumsum(step)])  # forward pass by cumulative minima
        w = fwd + np.minimum.accumulate(c2 - fwd)
        back = np.concatenate([np.cumsum(step[::-1])[::-1], [0.0]])  # and the backward pass
        w = np.maximum(back + np.minimum.accumulate((w - back)[::-1])[::-1], 0.0)
        v = np.sqrt(w)
        self.u, self.v = u, v
        self.a = (w[1:] - w[:-1]) / (2.0 * h)
        dt = 2.0 * h / np.maximum(v[:-1] + v[1:], 1e-300)
        self.t = np.concatenate([[0.0], np.cumsum(dt)])
        cell_int = u[:-1] * dt + v[:-1] * dt**2 / 2.0 + self.a * dt**3 / 6.0
        self.integral = np.concatenate([[0.0], np.cumsum(cell_int)])  # ∫ u dt at the nodes
        self.end = float(self.t[-1])

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """∫u dt, u, du/dt, d²u/dt² at times ``t`` (at rest before 0 and after the end)."""
        n = len(self.a)
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, n - 1)
        tau = np.clip(t, 0.0, self.end) - self.t[i]
        u0, v0, a = self.u[i], self.v[i], self.a[i]
        pos = u0 + tau * (v0 + tau * a / 2.0)
        integral = self.integral[i] + tau * (u0 + tau * (v0 / 2.0 + tau * a / 6.0))
        after = np.maximum(t - self.end, 0.0)
        inside = (t >= 0.0) & (t <= self.end)
        return (
            np.where(t < 0.0, 0.0, integral + after * self.u[-1]),
            np.where(t < 0.0, 0.0, pos),
            np.where(inside, v0 + tau * a, 0.0),
            np.where(inside, a, 0.0),
        )

    def averaged(self, times: np.ndarray, window: float) -> tuple[np.ndarray, ...]:
        """u, du/dt, d²u/dt² of u(t) averaged over [t − window, t]."""
        now, before = self.at(times), self.at(times - window)
        s = np.maximum.accumulate((now[0] - before[0]) / window)
        return (
            np.minimum(s, self.u[-1]),
            (now[1] - before[1]) / window,
            (now[2] - before[2]) / window,
        )


def range_min(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """min(x[lo[i] : hi[i] + 1]) for every i (a sparse table of minima over powers of two)."""
    table = [x]
    while 2 ** len(table) <= len(x):
        prev, half = table[-1], 2 ** (len(table) - 1)
        table.append(np.minimum(prev[:-half], prev[half:]))
    span = np.maximum(hi - lo + 1, 1)
    k = np.floor(np.log2(span)).astype(int)
    out = np.empty(len(lo))
    for level in np.unique(k).tolist():
        sel = k == level
        t = table[level]
        out[sel] = np.minimum(t[lo[sel]], t[hi[sel] - 2**level + 1])
    return out


LAND_MPS = 0.7  # the descent within LAND_SLOW_M of a touchdown: PX4's MPC_LAND_SPEED default
LAND_SLOW_M = 5.0  # PX4's MPC_LAND_ALT2 default: below it, the landing speed


def caps(path: RoundedPath, u: np.ndarray, lim: SpeedLimits) -> tuple[np.ndarray, np.ndarray]:
    """Caps on du/dt (at the nodes) and d²u/dt² (per cell) from the curve's derivatives in u.

    Flown at a steady du/dt the curve's acceleration is Q''·u̇² and its jerk Q'''·u̇³; Q'' split
    along and across Q' is the tangential and the lateral part (where the curve doubles back on
    itself, Q' = 0, all of it counts as lateral, and the verification finds the rest).
    """
    pos, d1, d2, d3 = path(u, 3)
    sig = np.linalg.norm(d1, axis=1)
    tan = d1 / np.maximum(sig, 1e-12)[:, None]
    along = np.einsum("ij,ij->i", tan, d2)
    across = np.linalg.norm(d2 - tan * along[:, None], axis=1)
    bend = np.linalg.norm(d2, axis=1)
    h2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # inf: no cap
        turn = np.where(
            h2 > (VERTICAL_H * sig) ** 2, (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / h2, 0.0
        )
        v = lim.cruise_mps / sig
        v = np.minimum(v, np.sqrt(lim.lateral_accel_mps2 / across))
        v = np.minimum(v, np.sqrt(0.5 * lim.accel_mps2 / np.abs(along)))
        v = np.minimum(v, np.where(d1[:, 2] > 0, lim.climb_mps / d1[:, 2], np.inf))
        v = np.minimum(v, np.where(d1[:, 2] < 0, lim.descent_mps / -d1[:, 2], np.inf))
        if lim.land_mps is not None:  # the last metres to a touchdown at the landing speed
            low = (pos[:, 2] - pos[-1, 2] < LAND_SLOW_M) & (d1[:, 2] < 0)
            v = np.minimum(v, np.where(low, lim.land_mps / -d1[:, 2], np.inf))
        v = np.minimum(v, lim.yaw_rate_rad_s / np.abs(turn))
        v = np.minimum(v, np.cbrt(lim.jerk_mps3 / np.linalg.norm(d3, axis=1)))
        v = np.maximum(v, 1e-6)
        a = np.minimum(lim.accel_mps2, 0.25 * lim.jerk_mps3 / (3.0 * v * bend))
    return v, np.minimum(a[:-1], a[1:])


class Timing(NamedTuple):
    """A timed path: sample times, the path parameter u and its first two time derivatives, the
    positions and the curve's first two derivatives in u there; the profile's grid and its arc
    length."""

    t: np.ndarray
    u: np.ndarray
    du: np.ndarray
    ddu: np.ndarray
    pos: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    grid: np.ndarray
    arc: np.ndarray


def time_path(path: RoundedPath, limits: SpeedLimits, dt_s: float, spacing_m: float) -> Timing:
    """The module docstring's steps: the path timed under ``limits``, sampled every ``dt_s``."""
    n = min(MAX_GRID, max(8, math.ceil(path.length / spacing_m)))
    u = np.linspace(0.0, path.length, n + 1)
    h = u[1] - u[0]
    window = limits.filter_s
    cap, accel = caps(path, u, limits)
    # the filter averages the speed at each point into the samples up to a window before and
    # after it is passed: the point keeps the caps of that stretch (as the profile times it)
    first = Profile(u, cap, accel)
    lo = np.searchsorted(u, first.at(first.t - window)[1], side="right") - 1
    hi = np.searchsorted(u, first.at(first.t + window)[1], side="left")
    cap = range_min(cap, np.clip(lo, 0, n), np.clip(hi, 0, n))
    scale = np.ones(n + 1)
    for attempt in range(MAX_PASSES + 8):
        cell_scale = np.minimum(scale[:-1], scale[1:])
        prof = Profile(u, cap * scale, accel * cell_scale**2)
        t = np.arange(math.ceil((prof.end + window) / dt_s) + 1) * dt_s
        ub, ub1, ub2 = prof.averaged(t, window)
        pos, d1, d2 = path(ub, 2)
        f = slowdown(sampled_motion(pos, dt_s), limits)
        bad = np.flatnonzero(f < 1.0 - VERIFY_TOL)
        if len(bad) == 0:
            break
        if attempt >= MAX_PASSES:  # not converging locally: slow the whole reference down
            scale *= 0.98 * float(f.min())
            continue
        # the stretch of path that sample k + 2 depends on: the window before it and the stencil
        lo = prof.at(t[bad + 2] - window - 2.0 * dt_s)[1]
        hi = prof.at(t[bad + 2] + 2.0 * dt_s)[1]
        i_lo = np.maximum(np.searchsorted(u, lo) - 1, 0)
        i_hi = np.minimum(np.searchsorted(u, hi) + 1, n)
        need = np.ones(n + 1)
        for a, b, fk in zip(i_lo.tolist(), i_hi.tolist(), f[bad].tolist(), strict=True):
            seg = need[a : b + 1]
            np.minimum(seg, fk, out=seg)
        scale *= np.where(need < 1.0, 0.99 * need, 1.0)
    sig = np.linalg.norm(path(u, 1)[1], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (sig[1:] + sig[:-1]) * h)])
    return Timing(t, ub, ub1, ub2, pos, d1, d2, u, arc)
