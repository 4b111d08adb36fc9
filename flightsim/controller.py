"""A cascaded multicopter controller, PX4-style, in the project's frames (ENU, FLU body).

    position P (+ velocity feed-forward)             100 Hz
    → velocity PID (+ acceleration feed-forward, anti-windup)
    → thrust vector: vertical priority, tilt limit, thrust limit
    → attitude P (ZYX Euler errors → body-rate setpoints)   250 Hz
    → body-rate PID (derivative on measurement, anti-windup)  every step
    → mixer (thrust linearised by the identified thrust curve in the vehicle's air; attitude first)
    → ESC inputs FR, AL, FL, AR

Gains and limits are frozen dataclasses with units in their names. The defaults of
:class:`Gains` are the design of ``flightsim.tuning`` for the plant identified from JSBSim's F450
(a test reruns identification and design and compares). The loop runs on Python floats: at
500 Hz a step must cost microseconds, and NumPy's per-call overhead would dominate.

Mixer signs (FLU torques; found by stepping each motor pair in JSBSim, see tuning.py):
    roll +  ← left motors (AL, FL);   pitch + (nose down) ← aft motors (AL, AR);
    yaw + (anticlockwise from above) ← FL, AR.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

from psoba.errors import InputError, is_number, require_numbers

from .atmosphere import density_kg_m3, temperature_offset_k
from .frames import G

if TYPE_CHECKING:
    from .trajectory import ReferencePoint
    from .vehicle import State

_INNER = ("step", "_attitude", "_rates_mix")  # a subclass changing one flies in Python
SPOOL_UP_S = 1.0  # on the gear the collective rises from idle to full over this (PX4: 1 s)


@dataclass(frozen=True)
class Plant:
    """What the controller knows of the vehicle: ``flightsim.tuning.identify()`` of JSBSim's F450.

    thrust per motor T(u) = thrust_a_n·u² + thrust_b_n·u (N) at throttle u ∈ [0, 1], static
    (the vehicle held at rest); the motors' first-order lag ``motor_tau_s`` behind a transport
    delay ``delay_s`` (ESC input to thrust and angular acceleration); angular acceleration per
    unit differential throttle about roll and pitch (rad/s² per unit); about yaw the reaction
    torque gives ``k_yaw_0`` at once (the motors' torque spinning the propellers up) falling to
    ``k_yaw`` steady with the same lag, ``yaw_delay_s`` behind the ESC input. The curve holds in
    air of ``air_density_kg_m3`` (the ISA at 500 m); in air of density ρ a throttle gives ρ/that
    of its thrust (T ∝ ρ·n², the ESC setting n): ``Controller`` inverts it at T·ρ₀/ρ.
    """

    mass_kg: float = 1.4
    thrust_a_n: float = 12.1354
    thrust_b_n: float = 3.3592
    motor_tau_s: float = 0.0522
    delay_s: float = 0.00511
    k_roll: float = 495.31
    k_pitch: float = 495.31
    k_yaw: float = 46.08
    k_yaw_0: float = 203.68
    yaw_delay_s: float = 0.00427
    air_density_kg_m3: float = 1.1673

    def __post_init__(self) -> None:
        require_numbers(self, [f.name for f in fields(self)], positive=True)

    def thrust_n(self, u: float) -> float:
        return (self.thrust_a_n * u + self.thrust_b_n) * u

    def throttle(self, thrust_n: float) -> float:
        """Throttle of one motor for a thrust (N), the inverse of the thrust curve."""
        a, b = self.thrust_a_n, self.thrust_b_n
        t = max(thrust_n, 0.0)
        return (-b + math.sqrt(b * b + 4.0 * a * t)) / (2.0 * a)

    @property
    def max_thrust_n(self) -> float:
        return 4.0 * self.thrust_n(1.0)

    @property
    def hover_throttle(self) -> float:
        return self.throttle(self.mass_kg * G / 4.0)

    @property
    def thrust_slope_n(self) -> float:
        """dT/du per motor at the hover throttle, N per unit throttle."""
        return 2.0 * self.thrust_a_n * self.hover_throttle + self.thrust_b_n


@dataclass(frozen=True)
class Gains:
    """Loop gains: ``flightsim.tuning.design(identify())`` for its default bandwidths.

    Regenerate on purpose with ``python -m flightsim.tuning`` and copy its "designed gains";
    ``tests/test_tuning.py`` fails when these drift from what the design gives.
    """

    pos_p: float = 1.4  # 1/s        horizontal position P
    pos_z_p: float = 1.8  # 1/s        vertical position P
    vel_p: float = 3.5  # 1/s        horizontal velocity PID, output acceleration
    vel_i: float = 1.225  # 1/s²
    vel_d: float = 0.0  # –
    vel_z_p: float = 5.0
    vel_z_i: float = 1.25
    vel_z_d: float = 0.0
    att_p: float = 6.0  # 1/s        roll/pitch
    att_yaw_p: float = 2.5  # 1/s
    rate_p: float = 0.0936  # throttle per rad/s      roll/pitch rate PID
    rate_i: float = 0.3277  # throttle per rad
    rate_d: float = 0.00342  # throttle per rad/s²
    rate_yaw_p: float = 0.0731
    rate_yaw_i: float = 0.0366
    rate_yaw_d: float = 0.0

    def __post_init__(self) -> None:
        require_numbers(self, [f.name for f in fields(self)], label="gain")
        require_numbers(
            self,
            ["pos_p", "pos_z_p", "vel_p", "vel_z_p", "att_p", "att_yaw_p", "rate_p", "rate_yaw_p"],
            positive=True,
            label="gain",
        )


@dataclass(frozen=True)
class Limits:
    """Controller limits (PX4's defaults as a starting point)."""

    tilt_max_rad: float = math.radians(45.0)
    rate_max_rad_s: float = math.radians(220.0)
    yaw_rate_max_rad_s: float = math.radians(120.0)
    speed_max_mps: float = 15.0  # horizontal velocity setpoint
    climb_max_mps: float = 4.0
    descent_max_mps: float = 3.0
    accel_up_max_mps2: float = 6.0
    accel_down_max_mps2: float = 4.0
    idle_throttle: float = 0.05
    vel_i_max_mps2: float = 3.0
    rate_i_max: float = 0.1
    yaw_authority: float = 0.15  # largest share of throttle the yaw loop may use

    def __post_init__(self) -> None:
        require_numbers(
            self, [f.name for f in fields(self) if f.name != "idle_throttle"], positive=True
        )
        if not 0 <= self.idle_throttle < 0.5:
            raise InputError(f"idle_throttle = {self.idle_throttle!r} must be in [0, 0.5)")
        if not 0 < self.tilt_max_rad < math.radians(80):
            raise InputError("tilt_max_rad must be between 0 and 80°")


@dataclass
class Diagnostics:
    """What the controller did in its last step (for the flight log)."""

    tilt_limited: bool = False
    thrust_limited: bool = False  # the collective at its cap, or the vertical demand clamped
    thrust_capped: bool = False  # the collective at its cap alone (the thrust ran out)
    motor_saturated: bool = False
    roll_sp: float = 0.0
    pitch_sp: float = 0.0
    yaw_sp: float = 0.0
    p_sp: float = 0.0
    q_sp: float = 0.0
    r_sp: float = 0.0
    thrust_sp_n: float = 0.0


class Controller:
    """The cascade; a :class:`flightsim.parts.FlightController`: ``step`` takes a state (ENU/FLU,
    :class:`flightsim.vehicle.State`) and a reference point, returns the four ESC inputs;
    ``diagnostics`` says what the last step did. While ``hold_integrators`` is set (by the flight
    loop, for a vehicle on its gear) no integrator moves (the ground holds the vehicle there) and
    the collective spools up from idle to full over ``SPOOL_UP_S``. The collective: the thrust
    demand through the thrust curve in the vehicle's air (the ISA at the state's altitude offset
    to ``air_temperature_c``, °C, at the start; None: the ISA), as autopilots scale thrust by the
    air-density ratio from baro and temperature."""

    hold_integrators: bool = False

    def __init__(
        self,
        plant: Plant | None = None,
        gains: Gains | None = None,
        limits: Limits | None = None,
        dt: float = 0.002,
        air_temperature_c: float | None = None,
    ) -> None:
        if not (air_temperature_c is None or is_number(air_temperature_c)):
            raise InputError(f"air_temperature_c = {air_temperature_c!r} must be a number")
        self.air_temperature_c = air_temperature_c
        self.plant = plant or Plant()
        self.gains = gains or Gains()
        self.limits = limits or Limits()
        self.dt = dt
        self.pos_every = max(1, round(0.01 / dt))  # 100 Hz
        self.att_every = max(1, round(0.004 / dt))  # 250 Hz
        self.diagnostics = Diagnostics()
        self.reset()

    @property
    def hover_throttle(self) -> float:
        """The ESC input that holds the plant in a hover in the air of the last position step
        (before it, the start's: :meth:`start_at`; before that, the identification's)."""
        p = self.plant
        return p.throttle(p.mass_kg * G / 4.0 * self._thrust_scale)

    def start_at(self, z_m: float) -> None:
        """The flight starts at ``z_m`` (m ASL): the air there fixes the temperature offset (the
        standard lapse above it) and the hover throttle (``fly``, before the spin-up; else the
        first position step at its state's altitude)."""
        self._offset_k = temperature_offset_k(self.air_temperature_c, z_m)
        self._thrust_scale = self.plant.air_density_kg_m3 / density_kg_m3(z_m, self._offset_k)
        self.u0 = self.hover_throttle

    def reset(self) -> None:
        self.k = 0
        self.hold_integrators = False
        self.iv = [0.0, 0.0, 0.0]
        self.ir = [0.0, 0.0, 0.0]
        self.prev_v = None
        self.prev_w = None
        self.acc_f = [0.0, 0.0, 0.0]
        self.rate_sp = (0.0, 0.0, 0.0)
        self.att_sp = (0.0, 0.0, 0.0)
        self.thrust_n, self._spool = self.plant.mass_kg * G, 0.0  # spool-up share on the gear
        self._offset_k = None  # the air's temperature offset, fixed at the start
        self._thrust_scale = 1.0  # identification's density over the air's
        self.u0 = self.plant.hover_throttle
        self.torque = (0.0, 0.0, 0.0)
        self.diagnostics = Diagnostics()
        lim = self.limits  # the limits the inner loops read every step
        self._rate_i_max, self._yaw_authority = lim.rate_i_max, lim.yaw_authority
        self._idle = lim.idle_throttle
        self._pos_dt = self.dt * self.pos_every  # the position loop's constants
        self._max_thrust = self.plant.max_thrust_n * 0.9  # in the identification's air
        self._tan_tilt = math.tan(lim.tilt_max_rad)

    # ------------------------------------------------------------------ loops
    def _position_velocity(self, s, ref) -> None:
        # on locals and constants kept by ``reset``: this runs at 100 Hz
        g, lim, m = self.gains, self.limits, self.plant.mass_kg
        dt = self._pos_dt
        (px, py, pz), (vx, vy, vz), (ax, ay, az), yaw_ref, _ = ref
        svx, svy, svz = s.vx, s.vy, s.vz
        # position P + velocity feed-forward
        vsx = vx + g.pos_p * (px - s.x)
        vsy = vy + g.pos_p * (py - s.y)
        vsz = vz + g.pos_z_p * (pz - s.z)
        h = math.hypot(vsx, vsy)
        vmax = lim.speed_max_mps
        if h > vmax:
            vsx, vsy = vsx * vmax / h, vsy * vmax / h
        vsz = min(max(vsz, -lim.descent_max_mps), lim.climb_max_mps)
        ex, ey, ez = vsx - svx, vsy - svy, vsz - svz
        # measured acceleration (for the D term on measurement), low-passed
        pv = self.prev_v
        qx, qy, qz = pv if pv is not None else (svx, svy, svz)
        self.prev_v = (svx, svy, svz)
        alpha = 0.5
        fx, fy, fz = self.acc_f
        fx += alpha * ((svx - qx) / dt - fx)
        fy += alpha * ((svy - qy) / dt - fy)
        fz += alpha * ((svz - qz) / dt - fz)
        self.acc_f = [fx, fy, fz]
        iv = self.iv
        iv0, iv1, iv2 = iv
        # velocity PID + acceleration feed-forward
        asx = ax + g.vel_p * ex + iv0 - g.vel_d * fx
        asy = ay + g.vel_p * ey + iv1 - g.vel_d * fy
        asz = az + g.vel_z_p * ez + iv2 - g.vel_z_d * fz
        # vertical priority: the vertical demand first, within its limits, the integrator's upward
        # share on top (the thrust the static curve promises and tilted rotors in wind do not give)
        up_max = lim.accel_up_max_mps2 + (iv2 if iv2 > 0.0 else 0.0)
        asz_c = min(max(asz, -lim.accel_down_max_mps2), up_max)
        up = G + asz_c
        # the air here (one pow): a throttle gives ρ/ρ_identified of the curve's thrust
        if self._offset_k is None:
            self.start_at(s.z)
        self._thrust_scale = k = self.plant.air_density_kg_m3 / density_kg_m3(s.z, self._offset_k)
        max_thrust = self._max_thrust / k  # a margin kept for attitude control
        # tilt limit, then what thrust is left
        rest = (max_thrust / m) ** 2 - up * up
        ah_max = min(up * self._tan_tilt, math.sqrt(rest if rest > 0.0 else 0.0))
        ah = math.hypot(asx, asy)
        tilt_limited = ah > ah_max
        if tilt_limited:
            asx, asy = asx * ah_max / ah, asy * ah_max / ah
        # anti-windup: integrate only where the output is not saturated in the error's direction
        held = self.hold_integrators
        vim = lim.vel_i_max_mps2
        if not (tilt_limited or held):
            iv[0] = min(max(iv0 + g.vel_i * ex * dt, -vim), vim)
            iv[1] = min(max(iv1 + g.vel_i * ey * dt, -vim), vim)
        # thrust vector → desired attitude (ZYX, FLU) with the reference yaw
        fx, fy, fz = asx, asy, up
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        bx, by, bz = fx / norm, fy / norm, fz / norm
        cy, sy = math.cos(yaw_ref), math.sin(yaw_ref)
        hx = cy * bx + sy * by
        hy = -sy * bx + cy * by
        roll_sp = math.atan2(-hy, math.sqrt(hx * hx + bz * bz))
        pitch_sp = math.atan2(hx, bz)
        self.att_sp = (roll_sp, pitch_sp, yaw_ref)
        # collective: the thrust vector's projection on the current body z axis
        roll, pitch, yaw = s.roll, s.pitch, s.yaw
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp_ = math.cos(pitch), math.sin(pitch)
        cyy, syy = math.cos(yaw), math.sin(yaw)
        b3x = cyy * cr * sp_ + syy * sr
        b3y = syy * cr * sp_ - cyy * sr
        b3z = cr * cp
        thrust = m * max(fx * b3x + fy * b3y + fz * b3z, 0.1 * G)
        self.thrust_n = thrust_n = thrust if thrust < max_thrust else max_thrust
        # vertical anti-windup: held where the demand is limited in the error's direction, but
        # upward only at the thrust limit
        free = asz_c == asz or (asz > asz_c) != (ez > 0) or (ez > 0 and thrust < max_thrust)
        if not held and free:
            iv[2] = min(max(iv2 + g.vel_z_i * ez * dt, -vim), vim)
        u0 = self.plant.throttle(thrust_n * k / 4.0)
        if held:  # on the gear: the motors spool up from rest, not stalled at a hover's command
            self._spool = cap = min(self._spool + dt / SPOOL_UP_S, 1.0)
            u0 = min(u0, self._idle + (1.0 - self._idle) * cap)
        self.u0 = u0
        d = self.diagnostics
        d.tilt_limited = tilt_limited
        d.thrust_capped, d.thrust_limited = (c := thrust > max_thrust), c or asz_c != asz
        d.roll_sp, d.pitch_sp, d.yaw_sp = roll_sp, pitch_sp, yaw_ref
        d.thrust_sp_n = thrust_n

    def _attitude(self, s, yaw_rate_ff: float) -> None:
        # comparisons instead of min/max calls, an error wrapped only when it is out of
        # (−π, π]: this runs at 250 Hz
        g, lim = self.gains, self.limits
        r_sp, p_sp, y_sp = self.att_sp
        roll, pitch, yaw = s.roll, s.pitch, s.yaw
        # Euler-rate setpoints from the attitude errors, then the ZYX kinematics to body rates
        e = r_sp - roll
        if not -math.pi < e <= math.pi:
            e = math.atan2(math.sin(e), math.cos(e))
        dphi = g.att_p * e
        e = p_sp - pitch
        if not -math.pi < e <= math.pi:
            e = math.atan2(math.sin(e), math.cos(e))
        dth = g.att_p * e
        e = y_sp - yaw
        if not -math.pi < e <= math.pi:
            e = math.atan2(math.sin(e), math.cos(e))
        dpsi = g.att_yaw_p * e + yaw_rate_ff
        ym = lim.yaw_rate_max_rad_s
        dpsi = ym if dpsi > ym else (-ym if dpsi < -ym else dpsi)
        sphi, cphi = math.sin(roll), math.cos(roll)
        sth, cth = math.sin(pitch), math.cos(pitch)
        p = dphi - sth * dpsi
        q = cphi * dth + sphi * cth * dpsi
        r = -sphi * dth + cphi * cth * dpsi
        rm = lim.rate_max_rad_s
        self.rate_sp = (
            rm if p > rm else (-rm if p < -rm else p),
            rm if q > rm else (-rm if q < -rm else q),
            ym if r > ym else (-ym if r < -ym else r),
        )
        d = self.diagnostics
        d.p_sp, d.q_sp, d.r_sp = self.rate_sp

    def _rates_mix(self, p: float, q: float, r: float) -> tuple[float, float, float, float]:
        """The body-rate PID on the rates (p, q, r) and the mixer: the ESC inputs.

        Unrolled on locals, with comparisons instead of min/max calls: this runs every
        simulation step."""
        g, dt = self.gains, self.dt
        pw = self.prev_w
        pp, pq, pr = pw if pw is not None else (p, q, r)
        self.prev_w = (p, q, r)
        sp_p, sp_q, sp_r = self.rate_sp
        ir = self.ir
        d = self.diagnostics
        ep, eq, er = sp_p - p, sp_q - q, sp_r - r
        tr = g.rate_p * ep + ir[0] - g.rate_d * (p - pp) / dt
        tp = g.rate_p * eq + ir[1] - g.rate_d * (q - pq) / dt
        ty = g.rate_yaw_p * er + ir[2] - g.rate_yaw_d * (r - pr) / dt
        # anti-windup: hold the integrators while saturated (and on the ground)
        if not (d.motor_saturated or self.hold_integrators):
            m = self._rate_i_max
            v = ir[0] + g.rate_i * ep * dt
            ir[0] = m if v > m else (-m if v < -m else v)
            v = ir[1] + g.rate_i * eq * dt
            ir[1] = m if v > m else (-m if v < -m else v)
            v = ir[2] + g.rate_yaw_i * er * dt
            ir[2] = m if v > m else (-m if v < -m else v)
        ya = self._yaw_authority
        ty = ya if ty > ya else (-ya if ty < -ya else ty)
        self.torque = (tr, tp, ty)
        # the mixer: saturation keeps the attitude first
        lo = self._idle
        u0 = self.u0
        m0 = -tr - tp - ty  # FR
        m1 = tr + tp - ty  # AL
        m2 = tr - tp + ty  # FL
        m3 = -tr + tp + ty  # AR
        top = m0 if m0 > m1 else m1
        top = top if top > m2 else m2
        top = top if top > m3 else m3
        bottom = m0 if m0 < m1 else m1
        bottom = bottom if bottom < m2 else m2
        bottom = bottom if bottom < m3 else m3
        saturated = False
        if top - bottom > 1.0 - lo:  # not even the torque fits: scale it (attitude before thrust)
            k = (1.0 - lo) / (top - bottom)
            m0, m1, m2, m3, top, bottom = m0 * k, m1 * k, m2 * k, m3 * k, top * k, bottom * k
            saturated = True
        if u0 + top > 1.0:
            u0 = 1.0 - top
            saturated = True
        elif u0 + bottom < lo:
            u0 = lo - bottom
            saturated = True
        d.motor_saturated = saturated
        return (u0 + m0, u0 + m1, u0 + m2, u0 + m3)

    def outer(self, s: State, ref: ReferencePoint) -> None:
        """The position and velocity loops alone (their step, every ``pos_every``-th): what the
        inner loops in JSBSim (``fcs_system``) need from Python."""
        self._position_velocity(s, ref)

    def fcs_system(
        self, motor_volts: float = 1.0, escs: list[str] | None = None, gyro_sigma=None
    ) -> str | None:
        """The inner loops (attitude, body rates, mixer) as a JSBSim ``<system>``
        (``flightsim.fcs``): the same discrete controller inside ``FGFDMExec.run``; None for a
        subclass with its own ``step`` or inner loops (``_attitude``, ``_rates_mix``: its loops
        are flown in Python); ``gyro_sigma``: on an IMU (``flightsim.fcs.fcs_system``)."""
        from .fcs import fcs_system

        if any(getattr(type(self), m) is not getattr(Controller, m) for m in _INNER):
            return None
        return fcs_system(self, motor_volts, escs, gyro_sigma)

    def step(self, s: State, ref: ReferencePoint) -> tuple[float, float, float, float]:
        """One control step towards ``ref`` (position, velocity and acceleration feed-forward,
        yaw and yaw-rate feed-forward, ENU) from the state ``s``."""
        k = self.k
        if k % self.pos_every == 0:
            self._position_velocity(s, ref)
        if k % self.att_every == 0:
            self._attitude(s, ref.yaw_rate)
        self.k = k + 1
        return self._rates_mix(s.p, s.q, s.r)
