"""How a flight ends: its exit statuses, and one small test for each way of ending.

Real outcomes *terminate* a flight, a limit *truncates* it (after Gymnasium). ``fly`` runs the
tests every physics step in this order: :func:`diverged`, :class:`TerrainContact` (the gear on
the ground, or the vehicle's footprint touching the terrain: a crash, a landing or a tip-over),
:func:`hit_building`; at ``CHECK_HZ`` :class:`LossOfControl` and :class:`Falling`; on logged
steps :func:`goal_reached`. Running to :func:`timeout_s` without any of them is
:func:`timed_out`. Each test returns None, or the status and a one-line message saying when and
where.

Loss of control follows ArduCopter's ``Copter::crash_check()`` and the fall ArduCopter's
``Copter::parachute_check()`` with ``AP_Parachute``'s sink-rate release, two separate rules (see
the classes).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from psoba.geometry import first_box_hit, first_prism_hit
from psoba.scene_ranges import MAX_STANDING_SLOPE_DEG

from .footprint import Footprint, HighestTerrain

if TYPE_CHECKING:
    from .controller import Diagnostics
    from .sim import FlightConfig
    from .vehicle import State

# Terrain. A flight that starts on the ground has taken off once its centre is more than
# TAKEN_OFF_M above the terrain. From then on a contact with the terrain (JSBSim's weight on
# wheels, or the vehicle's lowest point at or under the highest terrain within its rotor radius)
# is a touchdown: a landing if it comes down at TOUCHDOWN_MAX_MPS or slower, moves sideways at
# TOUCHDOWN_MAX_SIDE_MPS or slower and leans TOUCHDOWN_MAX_LEAN_RAD or less; a crash otherwise.
# On the ground before take-off, a lean past TOUCHDOWN_MAX_LEAN_RAD is a tip-over, a crash.
TAKEN_OFF_M = 0.5
TOUCHDOWN_MAX_MPS = 2.0
TOUCHDOWN_MAX_SIDE_MPS = 2.0
TOUCHDOWN_MAX_LEAN_RAD = math.radians(MAX_STANDING_SLOPE_DEG)  # the scene's standing limit too
# The loss-of-control rules run at this rate (ArduCopter runs them at its main loop's 400 Hz).
CHECK_HZ = 50.0
# ArduCopter's crash_check (ArduCopter/crash_check.cpp, lines 4–8).
CRASH_CHECK_TRIGGER_S = 2.0
CRASH_CHECK_ANGLE_DEVIATION_RAD = math.radians(30.0)
CRASH_CHECK_ANGLE_MIN_RAD = math.radians(15.0)
CRASH_CHECK_SPEED_MAX_MPS = 10.0
CRASH_CHECK_ACCEL_MAX_MPS2 = 3.0
ACCEL_FILTER_HZ = 1.0  # LAND_DETECTOR_ACCEL_LPF_CUTOFF, ArduCopter/config.h
# ArduCopter's parachute_check: PARACHUTE_CHECK_TRIGGER_SEC, PARACHUTE_CHECK_ANGLE_DEVIATION_DEG;
# AP_Parachute's sink-rate release after 1 s above CHUTE_CRT_SINK, which ArduPilot leaves to the
# user (0: off): here twice the 3 m/s descent limit of the controller and of the checks.
PARACHUTE_TRIGGER_S = 1.0
PARACHUTE_ANGLE_DEVIATION_RAD = math.radians(30.0)
CRITICAL_SINK_MPS = 6.0
CRITICAL_SINK_S = 1.0
# Goal: within the configured tolerance after the reference has ended and either slower than
# SETTLED_SPEED_MPS or past the configured settling time.
SETTLED_SPEED_MPS = 0.5
# Time allowed when the configuration sets none: TIMEOUT_FACTOR × the reference + TIMEOUT_MARGIN_S.
TIMEOUT_FACTOR = 1.5
TIMEOUT_MARGIN_S = 30.0


class ExitStatus(StrEnum):
    COMPLETED = "completed"
    CRASHED_TERRAIN = "crashed into the terrain"
    CRASHED_OBSTACLE = "crashed into a building"
    LOST_CONTROL = "lost control"
    FELL = "fell out of control"
    LANDED = "landed away from the goal"
    DIVERGED = "diverged"
    BATTERY_EMPTY = "battery empty"
    TIMED_OUT = "timed out"

    @property
    def terminated(self) -> bool:
        """A real outcome ended the flight early (a crash, a loss of control, a fall, a landing
        away from the goal, a divergence, the pack run empty)."""
        return self in (
            ExitStatus.CRASHED_TERRAIN,
            ExitStatus.CRASHED_OBSTACLE,
            ExitStatus.LOST_CONTROL,
            ExitStatus.FELL,
            ExitStatus.LANDED,
            ExitStatus.DIVERGED,
            ExitStatus.BATTERY_EMPTY,
        )

    @property
    def crashed(self) -> bool:
        """The vehicle hit something: the terrain or a building (a loss of control is not a crash)."""
        return self in (ExitStatus.CRASHED_TERRAIN, ExitStatus.CRASHED_OBSTACLE)

    @property
    def out_of_control(self) -> bool:
        """Either rule of control: ArduCopter's crash check or its parachute check."""
        return self in (ExitStatus.LOST_CONTROL, ExitStatus.FELL)

    @property
    def truncated(self) -> bool:
        """A limit ended it (the time allowed ran out)."""
        return self is ExitStatus.TIMED_OUT


Exit = tuple[ExitStatus, str]


def _at(s: State) -> str:
    return f"({s.x:.1f}, {s.y:.1f}, {s.z:.1f})"


def diverged(t: float, s: State) -> Exit | None:
    """The simulation has diverged: the state is NaN or infinite."""
    if math.isfinite(s.z) and math.isfinite(s.vx) and math.isfinite(s.roll):
        return None
    return ExitStatus.DIVERGED, f"the state became NaN at t = {t:.2f} s"


def battery_empty(t: float, s: State, clearance_m: float | None = None) -> Exit:
    """The pack has run empty (its state of charge reached 0): the motors stop; where, by the
    height above the terrain under the vehicle (``clearance_m``), else the altitude."""
    where = f"{s.z:.1f} m up" if clearance_m is None else f"{clearance_m:.1f} m above the ground"
    return ExitStatus.BATTERY_EMPTY, f"the battery ran empty at t = {t:.1f} s, {where}"


def took_off(clearance_m: float) -> bool:
    """A flight that started on the ground is airborne at this clearance of its centre."""
    return clearance_m > TAKEN_OFF_M


def touchdown(
    t: float, s: State, goal: tuple[float, float, float], tolerance_m: float, slope_deg: float = 0.0
) -> Exit:
    """An airborne vehicle touching the terrain: a crash if it comes down too fast, moves
    sideways too fast or leans too far (the constants above), or touches ground sloping
    ``slope_deg`` steeper than a vehicle on its gear stands on (``MAX_STANDING_SLOPE_DEG``: it
    tips over); else a landing, which ends the flight: at the goal (within ``tolerance_m``)
    completed, elsewhere landed away from it."""
    sink, side = -s.vz, math.hypot(s.vx, s.vy)
    lean = tilt_rad(s.roll, s.pitch)
    at = f"at t = {t:.2f} s at {_at(s)}"
    if slope_deg > MAX_STANDING_SLOPE_DEG:
        why = f"on ground sloping {slope_deg:.0f}° (a vehicle on its gear tips over past {MAX_STANDING_SLOPE_DEG:g}°)"
    elif sink > TOUCHDOWN_MAX_MPS:
        why = f"coming down at {sink:.1f} m/s (a landing is {TOUCHDOWN_MAX_MPS:g} m/s or slower)"
    elif side > TOUCHDOWN_MAX_SIDE_MPS:
        why = f"moving sideways at {side:.1f} m/s (a landing is {TOUCHDOWN_MAX_SIDE_MPS:g} m/s or slower)"
    elif lean > TOUCHDOWN_MAX_LEAN_RAD:
        why = f"leaning {math.degrees(lean):.0f}° (a landing is {math.degrees(TOUCHDOWN_MAX_LEAN_RAD):.0f}° or less)"
    else:
        dist = math.dist((s.x, s.y, s.z), goal)
        if dist <= tolerance_m:
            return ExitStatus.COMPLETED, f"landed at the goal ({dist:.2f} m off) {at}"
        return ExitStatus.LANDED, f"landed {dist:.1f} m from the goal at {sink:.1f} m/s {at}"
    return ExitStatus.CRASHED_TERRAIN, f"hit the terrain {why} {at}"


class TerrainContact:
    """Contact with the terrain, tested every physics step: the vehicle's gear on the ground
    (weight on wheels) or its footprint (``flightsim.footprint``) at or under the highest
    terrain within its rotor radius.

    The footprint is worked out only where a contact is possible: within ``near_m`` of the
    terrain under the centre (the vehicle's deepest reach plus the steepest rise of the terrain
    across a rotor radius).
    """

    def __init__(
        self,
        terrain,
        footprint: Footprint,
        goal: tuple[float, float, float],
        tolerance_m: float,
    ) -> None:
        self.fp, self.goal, self.tolerance_m = footprint, goal, tolerance_m
        self.terrain = terrain
        self.highest = HighestTerrain(terrain, footprint.rotor_radius_m)
        gx, gy = (np.abs(g).max(initial=0.0) for g in terrain._grad)
        self.near_m = footprint.max_below_m + footprint.rotor_radius_m * math.hypot(gx, gy)

    def touching(self, s: State, ground_m: float, wow: bool) -> bool:
        """The gear is on the ground or the footprint touches the terrain."""
        if wow:
            return True
        fp = self.fp
        if s.z - fp.max_below_m > ground_m + self.highest.rise_bound(s.x, s.y):
            return False
        c = math.cos(s.roll) * math.cos(s.pitch)
        sn = math.sqrt(max(0.0, 1.0 - c * c))
        low = s.z - max(fp.gear_below(c, sn), fp.rotor_below(c, sn))
        return low <= self.highest(s.x, s.y)

    def __call__(
        self, t: float, s: State, ground_m: float, wow: bool, airborne: bool
    ) -> Exit | None:
        """A touchdown once ``airborne`` (:func:`touchdown`); a tip-over on the ground before."""
        if airborne:
            if not self.touching(s, ground_m, wow):
                return None
            slope = math.degrees(float(self.terrain.slope(np.array([[s.x, s.y]]))[0]))
            return touchdown(t, s, self.goal, self.tolerance_m, slope)
        lean = tilt_rad(s.roll, s.pitch)
        if lean <= TOUCHDOWN_MAX_LEAN_RAD or not self.touching(s, ground_m, wow):
            return None
        return (
            ExitStatus.CRASHED_TERRAIN,
            f"tipped over on the ground ({math.degrees(lean):.0f}° lean) at t = {t:.2f} s at {_at(s)}",
        )


def hit_building(t: float, s: State, boxes, buildings, margin_m: float) -> Exit | None:
    """The vehicle reaches into one of ``buildings`` (``boxes``: their
    ``psoba.geometry.box_table``): its centre is within ``margin_m`` (at least the rotor
    radius) of a wall or the roof."""
    i = first_box_hit(boxes, s.x, s.y, s.z, margin_m)
    if i < 0:
        return None
    name = buildings[i].name or "a building"
    return ExitStatus.CRASHED_OBSTACLE, f"flew into {name} at t = {t:.2f} s at {_at(s)}"


def hit_prism(t: float, s: State, table, prisms, margin_m: float) -> Exit | None:
    """The vehicle reaches into one of the building ``prisms`` (``table``: their
    ``psoba.geometry.prism_table``): its centre is within ``margin_m`` (at least the rotor
    radius) of a wall or the roof."""
    i = first_prism_hit(table, s.x, s.y, s.z, margin_m)
    if i < 0:
        return None
    name = prisms[i].name or "a building"
    return ExitStatus.CRASHED_OBSTACLE, f"flew into {name} at t = {t:.2f} s at {_at(s)}"


def tilt_rad(roll: float, pitch: float) -> float:
    """Angle between the body's z axis and the vertical (ZYX Euler angles)."""
    return math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))


def thrust_axis(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """The body's z axis (the thrust's direction) in ENU for ZYX Euler angles (FLU body)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return cy * cr * sp + sy * sr, sy * cr * sp - cy * sr, cr * cp


def thrust_angle_error(s: State, d: Diagnostics) -> float:
    """Angle (rad) between the target thrust vector (the controller's attitude setpoint) and
    the vehicle's, as ArduPilot's ``AC_AttitudeControl::get_att_error_angle_deg`` ("the angle
    between the target thrust vector and the current thrust vector"): 25° of roll and 25° of
    pitch error are 34.8° of it."""
    a = thrust_axis(s.roll, s.pitch, s.yaw)
    b = thrust_axis(d.roll_sp, d.pitch_sp, d.yaw_sp)
    return math.acos(max(-1.0, min(1.0, a[0] * b[0] + a[1] * b[1] + a[2] * b[2])))


class LossOfControl:
    """ArduCopter's crash check, run at ``CHECK_HZ``: ``Copter::crash_check()`` in
    ArduCopter/crash_check.cpp, lines 22–97 of ArduPilot master at commit 33c58cc08b5f
    (peterbarker/ardupilot). Its counter runs while, all at once (else it restarts):

    - the vehicle is armed and flying, not landed (line 27): here airborne (``took_off``);
    - its 1 Hz low-passed earth-frame acceleration, gravity removed, is under
      ``CRASH_CHECK_ACCEL_MAX`` = 3 m/s² (lines 58–63; ``land_accel_ef_filter``);
    - it leans more than ``CRASH_CHECK_ANGLE_MIN_DEG`` = 15° (lines 65–70);
    - the angle between its target and actual thrust vectors (:func:`thrust_angle_error`) is
      more than ``CRASH_CHECK_ANGLE_DEVIATION_DEG`` = 30° (lines 72–77);
    - it moves slower than ``CRASH_CHECK_SPEED_MAX`` = 10 m/s (lines 79–84);

    and it has lost control once the counter reaches ``CRASH_CHECK_TRIGGER_SEC`` = 2 s
    (lines 86–96, where ArduCopter disarms). A falling vehicle accelerates and speeds up: that
    is :class:`Falling`'s rule, not this one.
    """

    def __init__(self) -> None:
        self.since: float | None = None
        self.t_prev: float | None = None
        self.v_prev = (0.0, 0.0, 0.0)
        self.acc = [0.0, 0.0, 0.0]

    def filtered_accel(self, t: float, s: State) -> float:
        """|a| low-passed at ``ACCEL_FILTER_HZ``, from the velocity's change since the last call."""
        v = (s.vx, s.vy, s.vz)
        if self.t_prev is not None and t > self.t_prev:
            dt = t - self.t_prev
            alpha = dt / (dt + 1.0 / (2.0 * math.pi * ACCEL_FILTER_HZ))
            for i in range(3):
                self.acc[i] += alpha * ((v[i] - self.v_prev[i]) / dt - self.acc[i])
        self.t_prev, self.v_prev = t, v
        a = self.acc
        return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])

    def __call__(self, t: float, s: State, d: Diagnostics, airborne: bool = True) -> Exit | None:
        acc = self.filtered_accel(t, s)
        if (
            not airborne
            or acc >= CRASH_CHECK_ACCEL_MAX_MPS2
            or tilt_rad(s.roll, s.pitch) <= CRASH_CHECK_ANGLE_MIN_RAD
            or thrust_angle_error(s, d) <= CRASH_CHECK_ANGLE_DEVIATION_RAD
            or math.sqrt(s.vx * s.vx + s.vy * s.vy + s.vz * s.vz) >= CRASH_CHECK_SPEED_MAX_MPS
        ):
            self.since = None
            return None
        if self.since is None:
            self.since = t
        if t - self.since < CRASH_CHECK_TRIGGER_S:
            return None
        return (
            ExitStatus.LOST_CONTROL,
            f"thrust {math.degrees(thrust_angle_error(s, d)):.0f}° off its target "
            f"(> {math.degrees(CRASH_CHECK_ANGLE_DEVIATION_RAD):.0f}°) at "
            f"{math.degrees(tilt_rad(s.roll, s.pitch)):.0f}° lean, slow and steady "
            f"(|a| {acc:.1f} m/s²), for {CRASH_CHECK_TRIGGER_S:g} s, at t = {t:.2f} s at {_at(s)}",
        )


class Falling:
    """ArduCopter's parachute check, run at ``CHECK_HZ``: ``Copter::parachute_check()`` in
    ArduCopter/crash_check.cpp and ``AP_Parachute::set_sink_rate`` / ``check_sink_rate`` in
    libraries/AP_Parachute/AP_Parachute.cpp, while airborne. Two ways to fall out of control:

    - sinking faster than ``CRITICAL_SINK_MPS`` (CHUTE_CRT_SINK) for more than 1 s;
    - the thrust vector more than ``PARACHUTE_CHECK_ANGLE_DEVIATION_DEG`` = 30° off its target:
      a counter that counts up (to ``PARACHUTE_CHECK_TRIGGER_SEC`` = 1 s) while it is and back
      down while it is not; the altitude is taken when it starts, it is cleared whenever the
      vehicle is not below that altitude, and at 1 s the vehicle has fallen out of control.

    ArduCopter also waits for CHUTE_ALT_MIN above home before the first count (a parachute
    needs height to open); a vehicle without one falls out of control at any height.
    """

    def __init__(self) -> None:
        self.sink_since: float | None = None
        self.count_s = 0.0
        self.z_start = 0.0
        self.t_prev: float | None = None

    def __call__(self, t: float, s: State, d: Diagnostics, airborne: bool = True) -> Exit | None:
        dt = 0.0 if self.t_prev is None else t - self.t_prev
        self.t_prev = t
        if not airborne:
            self.sink_since, self.count_s = None, 0.0
            return None
        sink = -s.vz
        if sink <= CRITICAL_SINK_MPS:
            self.sink_since = None
        elif self.sink_since is None:
            self.sink_since = t
        elif t - self.sink_since > CRITICAL_SINK_S:
            return (
                ExitStatus.FELL,
                f"sinking faster than {CRITICAL_SINK_MPS:g} m/s ({sink:.1f}) for "
                f"{CRITICAL_SINK_S:g} s, at t = {t:.2f} s at {_at(s)}",
            )
        if thrust_angle_error(s, d) <= PARACHUTE_ANGLE_DEVIATION_RAD:
            self.count_s = max(0.0, self.count_s - dt)
            return None
        started = self.count_s <= 0.0
        self.count_s = min(PARACHUTE_TRIGGER_S, self.count_s + dt)
        if started:
            self.z_start = s.z
            return None
        if s.z >= self.z_start:
            self.count_s = 0.0
            return None
        if self.count_s < PARACHUTE_TRIGGER_S - 1e-9:
            return None
        return (
            ExitStatus.FELL,
            f"thrust more than {math.degrees(PARACHUTE_ANGLE_DEVIATION_RAD):.0f}° off its target "
            f"for {PARACHUTE_TRIGGER_S:g} s while losing height ({self.z_start - s.z:.1f} m), "
            f"at t = {t:.2f} s at {_at(s)}",
        )


def goal_reached(
    t: float, s: State, goal: tuple[float, float, float], t_end_s: float, config: FlightConfig
) -> Exit | None:
    """After the reference's end (``t_end_s``) the vehicle has settled at the goal, or is within
    tolerance of it when the settling time is up."""
    if t < t_end_s:
        return None
    dist = math.dist((s.x, s.y, s.z), goal)
    if dist > config.goal_tolerance_m:
        return None
    speed = math.sqrt(s.vx**2 + s.vy**2 + s.vz**2)
    if speed >= SETTLED_SPEED_MPS and t < t_end_s + config.settle_s:
        return None
    return ExitStatus.COMPLETED, f"reached the goal ({dist:.2f} m off) at t = {t:.2f} s"


def timeout_s(duration_s: float, config: FlightConfig) -> float:
    """Simulated time allowed for a reference of ``duration_s``."""
    if config.timeout_s is not None:
        return config.timeout_s
    return TIMEOUT_FACTOR * duration_s + TIMEOUT_MARGIN_S


def timed_out(timeout: float) -> Exit:
    """The time allowed ran out before any other exit."""
    return ExitStatus.TIMED_OUT, f"the goal was not reached within {timeout:.0f} s"


def landed_where_meant(exit_, estimate, goal, tolerance_m: float):
    """A landing away from the goal is a landing at it where the vehicle believed it was there
    (the autopilot lands where its estimate says the goal is; the truth's distance from it is
    the navigation's error, for the checks to judge)."""
    status, _ = exit_
    if status is not ExitStatus.LANDED:
        return exit_
    dist = math.dist((estimate.x, estimate.y, estimate.z), goal)
    if dist > tolerance_m:
        return exit_
    return ExitStatus.COMPLETED, f"{exit_[1]}, where the navigation put the goal ({dist:.2f} m off)"


def no_battery() -> tuple[float, float, float]:
    return math.nan, math.nan, math.nan


def battery_figures(battery) -> dict[str, float]:
    if battery is None:
        return {}
    return {
        "energy_used_wh": battery.energy_used_wh,
        "battery_remaining_frac": max(battery.soc, 0.0),
        "min_battery_voltage_v": battery.min_voltage_v,
        "battery_temperature_c": battery.temperature_c,
        "battery_takeoff_temperature_c": battery.takeoff_temperature_c,
    }
