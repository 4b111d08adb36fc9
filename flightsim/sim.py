"""fly(): a timed reference flown by JSBSim's F450 under the cascade, over the scene's terrain.

Returns a :class:`FlightLog` of time-major arrays (after RotorPy's ``simulate``) and an exit
status that keeps real outcomes apart from limits (after Gymnasium): a crash into the terrain or
a building, a loss of control (ArduCopter's rule: leaning 15° or more with an attitude error of
30° or more, for 2 s) or a divergence to NaN *terminate* a flight; running out of time
*truncates* it. A diverging simulation ends with its status, never with an exception.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from psoba.errors import InputError
from psoba.scene import Scene, Wind

from .controller import Controller, Gains, Limits, Plant
from .frames import TangentPlane
from .trajectory import Reference
from .vehicle import Quadcopter

GEAR_M = 0.16  # the CG's height above the ground when the F450 stands on its legs
DEFAULT_ORIGIN = (36.5, -84.0)  # latitude, longitude of synthetic scenes (any will do)


class ExitStatus(StrEnum):
    COMPLETED = "completed"
    CRASHED_TERRAIN = "crashed into the terrain"
    CRASHED_OBSTACLE = "crashed into a building"
    LOST_CONTROL = "lost control"
    DIVERGED = "diverged"
    TIMED_OUT = "timed out"

    @property
    def terminated(self) -> bool:
        """A real outcome ended the flight early (a crash, a loss of control, a divergence)."""
        return self in (
            ExitStatus.CRASHED_TERRAIN,
            ExitStatus.CRASHED_OBSTACLE,
            ExitStatus.LOST_CONTROL,
            ExitStatus.DIVERGED,
        )

    @property
    def truncated(self) -> bool:
        """A limit ended it (the time allowed ran out)."""
        return self is ExitStatus.TIMED_OUT


@dataclass(frozen=True)
class FlightConfig:
    """How a flight is simulated.

    Attributes:
        rate_hz: JSBSim and rate-loop frequency (≥ 500 Hz).
        log_hz: frequency of the logged arrays.
        goal_tolerance_m: how close to the goal the vehicle must settle to complete.
        settle_s: time allowed after the reference ends to settle at the goal before the
            flight counts as completed anyway if within tolerance.
        timeout_s: simulated time allowed; None: 1.5 × the reference's duration + 30 s.
        verbose: let JSBSim's console messages through.
    """

    rate_hz: float = 500.0
    log_hz: float = 50.0
    goal_tolerance_m: float = 2.0
    settle_s: float = 3.0
    timeout_s: float | None = None
    verbose: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.log_hz, int | float) and 1 <= self.log_hz <= self.rate_hz):
            raise InputError(
                f"log rate {self.log_hz!r} Hz must be from 1 Hz to the simulation rate"
            )
        if not (self.goal_tolerance_m > 0 and self.settle_s >= 0):
            raise InputError("goal_tolerance_m must be > 0 and settle_s ≥ 0")
        if self.timeout_s is not None and not self.timeout_s > 0:
            raise InputError(f"timeout_s = {self.timeout_s!r} must be > 0")


@dataclass(frozen=True, eq=False)
class FlightLog:
    """A flight, time-major, sampled at ``log_hz``.

    Arrays (K = samples): t (K,) s; pos, vel (K, 3) ENU m, m/s; att (K, 3) roll, pitch, yaw rad
    (ZYX, FLU body in ENU); rates (K, 3) p, q, r rad/s (FLU); pos_sp, vel_sp (K, 3) the
    reference; att_sp (K, 3), rate_sp (K, 3) the controller's setpoints; esc (K, 4) FR, AL, FL, AR
    commands; thrust_sp_n (K,); terrain_m (K,) ground height under the vehicle; wind (K, 3) ENU
    m/s; tilt_limited, motor_saturated (K,) bool.
    Scalars: status, message, seed, duration_s (simulated), steps, motor_saturation_frac and
    tilt_limit_frac (over every step, not only logged ones), wall_time_s, rate_hz.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    att: np.ndarray
    rates: np.ndarray
    pos_sp: np.ndarray
    vel_sp: np.ndarray
    att_sp: np.ndarray
    rate_sp: np.ndarray
    esc: np.ndarray
    thrust_sp_n: np.ndarray
    terrain_m: np.ndarray
    wind: np.ndarray
    tilt_limited: np.ndarray
    motor_saturated: np.ndarray
    status: ExitStatus
    message: str
    seed: int
    duration_s: float
    steps: int
    motor_saturation_frac: float
    tilt_limit_frac: float
    wall_time_s: float
    rate_hz: float
    reference: Reference = field(repr=False)

    @property
    def tilt(self) -> np.ndarray:
        """(K,) angle between the body's z axis and the vertical, rad."""
        return np.arccos(np.clip(np.cos(self.att[:, 0]) * np.cos(self.att[:, 1]), -1.0, 1.0))

    @property
    def clearance(self) -> np.ndarray:
        return self.pos[:, 2] - self.terrain_m


def _plane(scene: Scene) -> TangentPlane:
    t = scene.terrain
    if t.crs:
        from psoba.dem import local_to_lonlat

        ((lon, lat),) = local_to_lonlat(t, np.array([[0.0, 0.0]]))
        return TangentPlane(lat, lon)
    return TangentPlane(*DEFAULT_ORIGIN)


class _Ground:
    """Bilinear terrain height at one point at a time, caching the current cell's coefficients."""

    def __init__(self, terrain) -> None:
        self.t = terrain
        self.nx = terrain.shape[1]
        self.ny = terrain.shape[0]
        self.cell = (-1, -1)
        self.c = (0.0, 0.0, 0.0, 0.0)

    def __call__(self, x: float, y: float) -> float:
        t = self.t
        fx = min(max((x - t.x0_m) / t.dx_m, 0.0), self.nx - 1.0)
        fy = min(max((y - t.y0_m) / t.dy_m, 0.0), self.ny - 1.0)
        i = min(int(fx), self.nx - 2)
        j = min(int(fy), self.ny - 2)
        if (i, j) != self.cell:
            self.cell = (i, j)
            self.c = tuple(float(v) for v in t._coef[j * (self.nx - 1) + i])
        tx, ty = fx - i, fy - j
        c0, c1, c2, c3 = self.c
        return c0 + tx * (c1 + ty * c3) + ty * c2


def fly(
    scene: Scene,
    reference: Reference,
    wind: Wind | None = None,
    seed: int = 0,
    config: FlightConfig | None = None,
    plant: Plant | None = None,
    gains: Gains | None = None,
    limits: Limits | None = None,
    progress=None,
) -> FlightLog:
    """Fly ``reference`` in ``scene`` (terrain, buildings) under ``wind`` (default: the scene's).

    Args:
        seed: seeds JSBSim's turbulence; recorded in the log.
        progress: optional callable(sim_time_s, total_s) called about once a simulated second.
    """
    config = config or FlightConfig()
    wind = scene.wind if wind is None else wind
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed {seed!r} must be a whole number ≥ 0")
    t_wall = time.perf_counter()
    ground = _Ground(scene.terrain)
    q = Quadcopter(_plane(scene), config.rate_hz, verbose=config.verbose)
    ctrl = Controller(plant, gains, limits, dt=q.dt)
    x0, y0, z0 = (float(v) for v in reference.pos[0])
    h0 = ground(x0, y0)
    if z0 < h0 - 1e-6:
        raise InputError(
            f"the reference starts {h0 - z0:.2f} m below the terrain at ({x0:.1f}, {y0:.1f}); start above the ground"
        )
    on_ground = z0 - h0 < 0.3
    yaw0 = float(reference.yaw[0])
    if on_ground:
        q.reset(x0, y0, h0 + GEAR_M, yaw0, h0, 0.0, seed=int(seed))
    else:
        q.reset(x0, y0, z0, yaw0, h0, ctrl.plant.hover_throttle, seed=int(seed))
    east, north, up = wind.steady_mps
    q.set_wind(north, east, -up)
    q.set_turbulence(wind.turbulence, wind.turbulence_wind_mps)
    gusts = sorted(wind.gusts, key=lambda g: g.start_s)

    dt = q.dt
    ref_dt = reference.dt_s
    R = np.column_stack([reference.pos, reference.vel, reference.acc, reference.yaw]).tolist()
    yaw_rate = reference.yaw_rate.tolist()
    n_ref = len(R)
    t_end_ref = reference.duration_s
    timeout = config.timeout_s if config.timeout_s is not None else 1.5 * t_end_ref + 30.0
    n_steps = math.ceil(timeout / dt)
    log_every = max(1, round(config.rate_hz / config.log_hz))
    gx, gy, gz = (float(v) for v in reference.pos[-1])
    rows: list[tuple] = []
    status = ExitStatus.TIMED_OUT
    message = f"the goal was not reached within {timeout:.0f} s"
    airborne = not on_ground
    sat_steps = tilt_steps = 0
    lost_since = None
    buildings = scene.buildings
    k = 0
    next_progress = 1.0
    state = q.state()
    for k in range(n_steps):
        t = k * dt
        i = int(t / ref_dt)
        ref = R[i] if i < n_ref else R[-1]
        yr = yaw_rate[i] if i < n_ref else 0.0
        while gusts and gusts[0].start_s <= t:
            gu = gusts.pop(0)
            q.cosine_gust(gu.rise_s, gu.hold_s, gu.magnitude_mps, *gu.direction)
        u = ctrl.step(state, ref, yr)
        q.set_motors(*u)
        d = ctrl.diag
        sat_steps += d.motor_saturated
        tilt_steps += d.tilt_limited
        state = q.state()
        h = ground(state.x, state.y)
        q.set_terrain(h)
        q.step()
        # ------------------------------------------------------------ outcomes
        if not (math.isfinite(state.z) and math.isfinite(state.vx) and math.isfinite(state.roll)):
            status, message = ExitStatus.DIVERGED, f"the state became NaN at t = {t:.2f} s"
            break
        clear = state.z - h
        if not airborne and clear > 0.5:
            airborne = True
        if airborne and clear < 0.1:
            status = ExitStatus.CRASHED_TERRAIN
            message = (
                f"hit the terrain at t = {t:.2f} s at ({state.x:.1f}, {state.y:.1f}, {state.z:.1f})"
            )
            rows.append(_row(t, state, ref, d, u, h, q))
            break
        if k % log_every == 0:
            rows.append(_row(t, state, ref, d, u, h, q))
            for b in buildings:
                (cx, cy), (w, dd, _) = b.center_m, b.size_m
                if abs(state.x - cx) < w / 2 and abs(state.y - cy) < dd / 2 and state.z < b.roof_m:
                    status = ExitStatus.CRASHED_OBSTACLE
                    message = f"flew into {b.name or 'a building'} at t = {t:.2f} s at ({state.x:.1f}, {state.y:.1f}, {state.z:.1f})"
                    break
            if status is ExitStatus.CRASHED_OBSTACLE:
                break
            tilt = math.acos(max(-1.0, min(1.0, math.cos(state.roll) * math.cos(state.pitch))))
            err = max(abs(state.roll - d.roll_sp), abs(state.pitch - d.pitch_sp))
            if tilt >= math.radians(15) and err >= math.radians(30):
                lost_since = t if lost_since is None else lost_since
                if t - lost_since >= 2.0:
                    status, message = (
                        ExitStatus.LOST_CONTROL,
                        f"attitude error ≥ 30° at ≥ 15° lean for 2 s, at t = {t:.2f} s",
                    )
                    break
            else:
                lost_since = None
            if t >= t_end_ref:
                dist = math.dist((state.x, state.y, state.z), (gx, gy, gz))
                speed = math.sqrt(state.vx**2 + state.vy**2 + state.vz**2)
                if dist <= config.goal_tolerance_m and (
                    speed < 0.5 or t >= t_end_ref + config.settle_s
                ):
                    status, message = (
                        ExitStatus.COMPLETED,
                        f"reached the goal ({dist:.2f} m off) at t = {t:.2f} s",
                    )
                    break
        if progress is not None and t >= next_progress:
            progress(t, t_end_ref)
            next_progress += 1.0
    steps = k + 1
    arr = np.array(rows, dtype=float) if rows else np.zeros((0, 40))
    cols = {
        "t": arr[:, 0],
        "pos": arr[:, 1:4],
        "vel": arr[:, 4:7],
        "att": arr[:, 7:10],
        "rates": arr[:, 10:13],
        "pos_sp": arr[:, 13:16],
        "vel_sp": arr[:, 16:19],
        "att_sp": arr[:, 19:22],
        "rate_sp": arr[:, 22:25],
        "esc": arr[:, 25:29],
        "thrust_sp_n": arr[:, 29],
        "terrain_m": arr[:, 30],
        "wind": arr[:, 31:34],
        "tilt_limited": arr[:, 34].astype(bool),
        "motor_saturated": arr[:, 35].astype(bool),
    }
    return FlightLog(
        **cols,
        status=status,
        message=message,
        seed=int(seed),
        duration_s=steps * dt,
        steps=steps,
        motor_saturation_frac=sat_steps / steps,
        tilt_limit_frac=tilt_steps / steps,
        wall_time_s=time.perf_counter() - t_wall,
        rate_hz=config.rate_hz,
        reference=reference,
    )


def _row(t, s, ref, d, u, h, q) -> tuple:
    w = q.wind_enu()
    return (
        t,
        s.x,
        s.y,
        s.z,
        s.vx,
        s.vy,
        s.vz,
        s.roll,
        s.pitch,
        s.yaw,
        s.p,
        s.q,
        s.r,
        ref[0],
        ref[1],
        ref[2],
        ref[3],
        ref[4],
        ref[5],
        d.roll_sp,
        d.pitch_sp,
        d.yaw_sp,
        d.p_sp,
        d.q_sp,
        d.r_sp,
        u[0],
        u[1],
        u[2],
        u[3],
        d.thrust_sp_n,
        h,
        w[0],
        w[1],
        w[2],
        float(d.tilt_limited),
        float(d.motor_saturated),
    )
