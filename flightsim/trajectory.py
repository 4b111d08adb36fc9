"""A curve → a timed reference: position, velocity, acceleration and yaw along the path.

    ref = timed_reference(curve, SpeedLimits(cruise_mps=5.0))

Every limit of :class:`SpeedLimits` (speed, climb and descent rates, tangential and lateral
acceleration, jerk) holds on the reference's own samples, measured by finite differences of the
sampled positions (:func:`sampled_motion`, :func:`peaks`): by construction, then by a final
verification. The polyline is first rounded (``flightsim.path``: every corner, a vertical
take-off leg's too, blended over a width of its own into a curve whose third derivative is
continuous), then timed (``flightsim.profile``: speed caps from the curve, a forward–backward
speed profile, a box filter of 2·a_max / j_max on s(t) that bounds the jerk, and a verification
that slows down wherever a sample still exceeds a limit).

Velocity and acceleration are those of the sampled curve, in closed form (Q'·u̇, Q''·u̇² + Q'·ü,
u the path parameter); yaw points along the horizontal direction of travel (held where the path
is vertical). A reference remembers its polyline, so that :meth:`Reference.starting_at` can
rebuild it from where a vehicle standing at its start really has its centre of gravity.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from psoba.errors import InputError, require_numbers

from .path import RoundedPath
from .profile import LAND_MPS, LAND_SLOW_M, VERTICAL_H, sampled_motion, time_path  # noqa: F401

CURVE_SPACING_M = 0.25  # the spacing of Reference.curve (cross-track), at most 20 000 points


@dataclass(frozen=True)
class SpeedLimits:
    """Limits of the speed profile (m/s, m/s², m/s³, rad/s). ``land_mps``: for a path that ends
    touching down, the descent within ``LAND_SLOW_M`` of its end's height (None: the path ends
    in the air, or no such slowing)."""

    cruise_mps: float = 10.0
    climb_mps: float = 3.0
    descent_mps: float = 2.0
    accel_mps2: float = 2.0
    lateral_accel_mps2: float = 3.0
    jerk_mps3: float = 4.0
    yaw_rate_rad_s: float = math.radians(60.0)
    land_mps: float | None = None

    def __post_init__(self) -> None:
        names = [f.name for f in fields(self) if f.name != "land_mps" or self.land_mps is not None]
        require_numbers(self, names, positive=True, label="speed limit")

    @property
    def filter_s(self) -> float:
        """The length of the averaging window that bounds the jerk, 2·a_max / j_max."""
        return 2.0 * self.accel_mps2 / self.jerk_mps3


class ReferencePoint(NamedTuple):
    """One sample of a reference, what the controller tracks (ENU; m, m/s, m/s², rad, rad/s)."""

    pos: tuple[float, float, float]
    vel: tuple[float, float, float]
    acc: tuple[float, float, float]
    yaw: float
    yaw_rate: float = 0.0


@dataclass(frozen=True, eq=False)
class Reference:
    """A timed reference, time-major arrays sampled every ``dt_s``.

    Attributes:
        t: (M,) s.  s: (M,) distance along the path, m.  pos, vel, acc: (M, 3) ENU.
        yaw, yaw_rate: (M,).  curve: (N, 3) the path flown (the rounded curve, sampled every
        25 cm or finer); curve_s: (N,) its arc length.  limits: what shaped the profile.
        source: the polyline it was built from; build: builds a reference of the same kind
        from another polyline (for :meth:`starting_at`).
    """

    t: np.ndarray
    s: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    curve: np.ndarray
    curve_s: np.ndarray
    limits: SpeedLimits
    dt_s: float
    source: np.ndarray | None = None
    build: Callable[[np.ndarray], Reference] | None = None

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    @property
    def length_m(self) -> float:
        return float(self.curve_s[-1])

    def points(self) -> list[ReferencePoint]:
        """Every sample as a :class:`ReferencePoint` (Python floats, for the control loop)."""
        columns = (
            zip(*self.pos.T.tolist(), strict=True),
            zip(*self.vel.T.tolist(), strict=True),
            zip(*self.acc.T.tolist(), strict=True),
            self.yaw.tolist(),
            self.yaw_rate.tolist(),
        )
        return list(map(ReferencePoint._make, zip(*columns, strict=True)))

    def hold(self) -> ReferencePoint:
        """The point held once the reference has ended: its last sample, turning no more."""
        return ReferencePoint(
            tuple(self.pos[-1].tolist()),
            tuple(self.vel[-1].tolist()),
            tuple(self.acc[-1].tolist()),
            float(self.yaw[-1]),
            0.0,
        )

    def starting_at(self, z_m: float) -> Reference:
        """This reference rebuilt to start at height ``z_m`` above its first point's spot (the
        centre of gravity of a vehicle standing there): points of a vertical leg below ``z_m``
        are dropped. Itself if it starts that high already or cannot be rebuilt."""
        src = self.source
        if self.build is None or src is None or z_m <= src[0, 2]:
            return self
        first = 1
        while (
            first < len(src)
            and math.hypot(*(src[first, :2] - src[0, :2])) < 1e-6
            and src[first, 2] <= z_m
        ):
            first += 1
        start = np.array([[src[0, 0], src[0, 1], z_m]])
        rest = src[first:]
        if len(rest) == 0 or np.linalg.norm(rest - start, axis=1).max() < 1e-6:
            return self
        return self.build(np.vstack([start, rest]))


def peaks(ref: Reference) -> dict[str, float]:
    """The largest speed, climb, descent, accelerations and jerk on ``ref``'s samples."""
    m = sampled_motion(ref.pos, ref.dt_s)
    return {
        "speed": float(m["speed"].max()),
        "climb": float(m["climb"].max()),
        "descent": float(-m["climb"].min()),
        "accel": float(m["accel"].max()),
        "lateral": float(m["lateral"].max()),
        "jerk": float(m["jerk"].max()),
    }


def timed_reference(
    curve: np.ndarray,
    limits: SpeedLimits | None = None,
    dt_s: float = 0.01,
    spacing_m: float = 0.05,
) -> Reference:
    """Time-parametrise a curve (N ≥ 2, 3) under ``limits``; see the module docstring."""
    limits = limits or SpeedLimits()
    c = np.asarray(curve, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3:
        raise InputError(f"a curve is an (N, 3) array of points, got shape {c.shape}")
    if len(c) < 2:
        raise InputError(f"a curve needs at least two points, got {len(c)}")
    if not np.all(np.isfinite(c)):
        raise InputError(
            f"the curve has {int(np.sum(~np.isfinite(c)))} coordinates that are NaN or infinite"
        )
    if not (isinstance(dt_s, int | float) and 0 < dt_s <= 1):
        raise InputError(f"reference step dt_s = {dt_s!r} must be in (0, 1] s")
    if not (isinstance(spacing_m, int | float) and 0 < spacing_m <= 10):
        raise InputError(f"profile spacing spacing_m = {spacing_m!r} must be in (0, 10] m")
    path = RoundedPath(c)
    if path.length < 1e-6:
        raise InputError("the curve has no length: its points all coincide")
    t, ub, ub1, ub2, pos, d1, d2, u, arc = time_path(path, limits, float(dt_s), spacing_m)
    vel = d1 * ub1[:, None]
    acc = d2 * (ub1**2)[:, None] + d1 * ub2[:, None]
    yaw, yaw_rate = _heading(d1, d2, ub1, limits)
    m = min(20_001, max(2, math.ceil(path.length / CURVE_SPACING_M) + 1))
    uc = np.linspace(0.0, path.length, m)
    return Reference(
        t=t,
        s=np.interp(ub, u, arc),
        pos=pos,
        vel=vel,
        acc=acc,
        yaw=yaw,
        yaw_rate=yaw_rate,
        curve=path(uc)[0],
        curve_s=np.interp(uc, u, arc),
        limits=limits,
        dt_s=float(dt_s),
        source=c.copy(),
        build=functools.partial(timed_reference, limits=limits, dt_s=dt_s, spacing_m=spacing_m),
    )


def _heading(d1, d2, speed, lim: SpeedLimits) -> tuple[np.ndarray, np.ndarray]:
    """Yaw along the horizontal direction of travel (held where vertical) and its rate."""
    h2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    horiz = h2 > (VERTICAL_H * VERTICAL_H) * np.einsum("ij,ij->i", d1, d1)
    heading = np.zeros(len(h2))
    if horiz.any():
        idx = np.maximum.accumulate(np.where(horiz, np.arange(len(h2)), 0))
        idx[: int(np.argmax(horiz))] = int(np.argmax(horiz))
        heading = np.unwrap(np.arctan2(d1[idx, 1], d1[idx, 0]))
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(horiz, (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / h2 * speed, 0.0)
    return heading, np.clip(rate, -lim.yaw_rate_rad_s, lim.yaw_rate_rad_s)


def cross_track(ref: Reference, points: np.ndarray) -> np.ndarray:
    """Distance (m) from each of the (K, 3) points to the reference's path polyline.

    A KD-tree over the path's vertices (``ref.curve``: for a timed reference the rounded curve,
    every 25 cm or finer) finds the four nearest vertices; the distance is the least to the
    segments that meet at them. The nearest segment touches one of them unless the path doubles
    back on itself within a few metres of the point.
    """
    from scipy.spatial import cKDTree

    c = ref.curve
    pts = np.asarray(points, dtype=float)
    if len(c) < 2:
        return np.linalg.norm(pts - c[0], axis=1)
    k = min(4, len(c))
    _, near = cKDTree(c).query(pts, k=k)
    near = near.reshape(len(pts), k)
    best = np.full(len(pts), np.inf)
    for lo in [
        near[:, j] + off for j in range(k) for off in (-1, 0)
    ]:  # segments at the nearest vertices
        lo = np.clip(lo, 0, len(c) - 2)
        a, b = c[lo], c[lo + 1]
        ab = b - a
        t = np.clip(
            np.einsum("ij,ij->i", pts - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
            0.0,
            1.0,
        )
        best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * ab), axis=1))
    return best


def constant_speed_reference(points: np.ndarray, speed_mps: float, dt_s: float = 0.01) -> Reference:
    """A polyline flown at one speed from the first point on, corners and climbs as they come.

    No limit is respected: this is the reference a planner that ignores the vehicle would hand
    over (and what the checks must catch), not one to fly.
    """
    c = np.asarray(points, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3 or len(c) < 2 or not np.all(np.isfinite(c)):
        raise InputError("a polyline is an (N ≥ 2, 3) array of finite points")
    if not (speed_mps > 0 and math.isfinite(speed_mps)):
        raise InputError(f"speed {speed_mps!r} m/s must be a positive number")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(c, axis=0), axis=1) > 1e-9])
    p = c[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = np.arange(0.0, s[-1] / speed_mps + dt_s, dt_s)
    s_t = np.minimum(t * speed_mps, s[-1])
    pos = np.column_stack([np.interp(s_t, s, p[:, k]) for k in range(3)])
    vel = np.gradient(pos, t, axis=0)
    acc = np.gradient(vel, t, axis=0)
    yaw = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    return Reference(
        t=t,
        s=s_t,
        pos=pos,
        vel=vel,
        acc=acc,
        yaw=yaw,
        yaw_rate=np.gradient(yaw, t),
        curve=p,
        curve_s=s,
        limits=SpeedLimits(cruise_mps=speed_mps),
        dt_s=float(dt_s),
        source=c.copy(),
        build=functools.partial(constant_speed_reference, speed_mps=speed_mps, dt_s=dt_s),
    )


def main() -> None:
    """``python -m flightsim.trajectory``: the peaks of the references of both built-in scenes'
    plans (seed 1, the take-off and landing legs added, from where the F450 stands), measured on
    the samples against their limits."""
    from psoba.planner import plan
    from psoba.scene import load_scene

    from .vehicle import Quadcopter

    names = ("speed", "climb", "descent", "accel", "lateral", "jerk")
    print(f"{'scene':10s} {'duration s':>10s} " + " ".join(f"{n:>13s}" for n in names))
    for name in ("paper", "real_dem"):
        scene = load_scene(name)
        m = scene.mission
        legs = [np.array([m.start_m])] if m.takeoff_m != m.start_m else []
        legs.append(plan(scene, "psoba", rng=1).curve)
        legs += [np.array([m.goal_m])] if m.landing_m != m.goal_m else []
        lim = SpeedLimits(cruise_mps=m.cruise_speed_mps)
        ref = timed_reference(np.vstack(legs), lim)
        ground = float(scene.terrain.height(ref.pos[:1, :2])[0])
        if ref.pos[0, 2] - ground < 0.3:
            ref = ref.starting_at(ground + Quadcopter.gear_m)
        got = peaks(ref)
        allowed = (lim.cruise_mps, lim.climb_mps, lim.descent_mps, lim.accel_mps2)
        allowed += (lim.lateral_accel_mps2, lim.jerk_mps3)
        cells = " ".join(f"{got[n]:6.3f} / {a:4.1f}" for n, a in zip(names, allowed, strict=True))
        print(f"{name:10s} {ref.duration_s:10.2f} {cells}")


if __name__ == "__main__":
    main()
