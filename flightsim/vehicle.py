"""The JSBSim vehicle: a quadcopter of ``flightsim.vehicles`` (JSBSim's bundled F450, or our
``m300class`` from this package's ``models/`` folder), with its battery.

Everything JSBSim speaks (NED, feet, geodetic, FRD body axes) is converted here to the project's
ENU metres and FLU body axes (frames.py), and nowhere else; velocities and winds through the
geodetic map's Jacobian at the vehicle (``TangentPlane.scale``, refreshed on every read of the
state, the winds written with the latest). Every step, the height of the
project's terrain under the vehicle is written to ``position/terrain-elevation-asl-ft``, so that
JSBSim's ground contact is the real terrain.

JSBSim's console output is routed through a logger of ours: nothing reaches the user's terminal
unless ``verbose`` is set. Loading the F450 logs "INCOMPATIBLE CFG FILE" (a version header) and
"Failed to tie property fcs/accel…" (duplicate sensor names); both are harmless and are kept in
``messages`` like everything else.

Motors: ESC inputs ``fcs/cmd{FR,AL,FL,AR}_ext_nd`` (engines 0 FR, 1 AL, 2 FL, 3 AR) on top of
``fcs/throttle-cmd-norm`` (held at 0). The bundled rate loop (``fcs/ScasEngage``) stays off: the
project flies its own cascade (controller.py).

Size (``footprint``, ``flightsim.footprint``): read from the model's own files, the rotor hubs'
places (its propulsion section), the propeller's diameter (its thruster file in ``engine/``) and
the gear's contact points (its ground reactions).

Battery (``flightsim.battery``): after each step the motors' electrical power (JSBSim's motor
voltage, the model's ``maxvolts`` × the ESC input, times each motor's current) is drawn from the
pack; the next commands are scaled by the terminal voltage over ``maxvolts`` (at most 1: the ESCs
regulate down to the voltage the motors were modelled at). The F450's 4S pack stays above its
motors' 14.63 V down to about 15 % charge, so its thrust is the model's until then. Ground
contact: ``gear/wow``, JSBSim's weight on wheels, read by :meth:`Quadcopter.on_ground`.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass

import jsbsim

from psoba.errors import InputError, require_int, require_numbers

from .aircraft import f450_footprint, model_footprint, motor_volts
from .battery import Battery
from .fcs import FcsLink, esc_outputs, model_with_fcs
from .frames import (
    FT,
    TangentPlane,
    enu_from_ned,
    euler_ned_from_enu,
    ned_from_enu,
    wrap_pi,
)
from .jsbsim_log import _logger
from .turbulence import Dryden, wind_factor
from .vehicles import DEFAULT_VEHICLE, Loadout, VehicleSpec, vehicle_spec

MOTORS = ("FR", "AL", "FL", "AR")
WEATHER_HZ = 50.0  # updates of the mean wind's profile and the turbulence a second
MAX_RATE_HZ = 5000.0  # above this a finer step only costs time


def new_fdm(spec: VehicleSpec, system: str | None = None) -> jsbsim.FGFDMExec:
    """A fresh JSBSim of the vehicle's model (RuntimeError if it does not load); ``system``: a
    ``<system>`` added to it (``flightsim.fcs``)."""
    root = spec.jsbsim_root
    fdm = jsbsim.FGFDMExec(root, None)
    fdm.set_debug_level(0)
    if system is None:
        ok = fdm.load_model(spec.model)
    else:
        path, model = model_with_fcs(root, spec.model, system)
        ok = fdm.load_model_with_paths(
            model, path, os.path.join(root, "engine"), os.path.join(root, "systems")
        )
    if not ok:
        raise RuntimeError(f"JSBSim could not load the {spec.model} model from {root}")
    return fdm


@dataclass(slots=True)
class State:
    """Vehicle state in the project's frames (ENU metres, FLU body rates, radians)."""

    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    roll: float
    pitch: float
    yaw: float
    p: float
    q: float
    r: float


class Quadcopter:
    """A JSBSim quadcopter at a fixed step; a :class:`flightsim.parts.Vehicle`.

    Args:
        plane: the map of local ENU to geodetic for JSBSim (``frames.TangentPlane``).
        rate_hz: simulation rate; None: the vehicle's own (``VehicleSpec.rate_hz``, also the
            lowest allowed: below it the model's results depend on the step).
        verbose: let JSBSim's messages through to the terminal.
        esc_delay_steps: a pure transport delay of the motor commands, in steps (calls of
            ``set_motors``, one a step): a test of the controller's delay margin. 0: none.
        load: the vehicle, its payload and its pack's charge (default: the F450, full).
        battery: draw the motors' power from the pack and feed its voltage back (False: the
            motors always see their full voltage, as for the plant's identification).
        air_temperature_c: the air at the take-off point, °C: JSBSim's standard atmosphere
            offset to it (``atmosphere/delta-T``, the same at every height), and the pack's
            cells start from it (``flightsim.battery``). None: the standard atmosphere as it
            is and the pack held at 25 °C.
    """

    gear_m = 0.16  # the F450's; an instance has its vehicle's (``flightsim.vehicles``)
    footprint = f450_footprint()

    def __init__(
        self,
        plane: TangentPlane,
        rate_hz: float | None = None,
        verbose: bool = False,
        esc_delay_steps: int = 0,
        load: Loadout | None = None,
        battery: bool = True,
        air_temperature_c: float | None = None,
    ) -> None:
        self.load = load or Loadout(vehicle_spec(DEFAULT_VEHICLE))
        self.spec: VehicleSpec = self.load.spec
        self.rate_hz = self.spec.rate_hz if rate_hz is None else rate_hz
        self.air_temperature_c = air_temperature_c
        require_numbers(self, ["rate_hz"], positive=True, label="simulation")
        require_int(esc_delay_steps, "esc_delay_steps", 0)
        self.esc_delay_steps = int(esc_delay_steps)
        self._queue: deque = deque()
        low = self.spec.rate_hz
        if not low <= self.rate_hz <= MAX_RATE_HZ:
            raise InputError(
                f"simulation rate {self.rate_hz!r} Hz cannot be run: the {self.spec.name} model "
                f"needs {low:g} Hz or more (and more than {MAX_RATE_HZ:g} Hz only wastes time); "
                f"give a rate from {low:g} to {MAX_RATE_HZ:g} Hz"
            )
        self.gear_m = self.spec.gear_m
        self.footprint = model_footprint(self.spec.jsbsim_root, self.spec.model)
        self.motor_volts = motor_volts(self.spec.jsbsim_root, self.spec.model)
        self.esc_outputs = esc_outputs(self.spec.jsbsim_root, self.spec.model)
        self.log = _logger(verbose)
        self.plane = plane
        self.dt = 1.0 / self.rate_hz
        self.weather_every = max(1, round(self.rate_hz / WEATHER_HZ))  # steps per update
        pack, soc = self.spec.pack, self.load.battery_soc
        self.battery = Battery(pack, self.dt, soc, air_temperature_c) if battery else None
        self._ratio = 1.0
        self._raw = (0.0, 0.0, 0.0, 0.0)
        self._seed, self._dryden, self._w20 = 0, None, 0.0
        self._wind_ref = (0.0, 0.0, 0.0)
        self._k = (1.0, 1.0)  # the map's (k_e, k_n) at the vehicle (frames.TangentPlane.scale)
        self._system = self._loaded = None  # the flight control system added (flightsim.fcs)
        self._load()

    def use_fcs(self, system: str | None) -> None:
        """Fly the next flights with ``system`` (``flightsim.fcs.fcs_system``) added to the model,
        None: the model alone; loaded at the next :meth:`reset`. ``fcs``: its properties."""
        self._system = system

    def _load(self) -> None:
        """A fresh model (JSBSim keeps state a reset does not clear: propellers, turbulence)."""
        try:
            fdm = new_fdm(self.spec, self._system)
        except RuntimeError as exc:
            raise RuntimeError(f"{exc}; reinstall jsbsim or psoba-flight") from None
        fdm.set_dt(self.dt)
        self.fdm = fdm
        self._loaded = self._system
        self.fcs = FcsLink(fdm) if self._system is not None else None
        pm = fdm.get_property_manager()

        def node(name):
            return pm.get_node(name, True)

        if self.load.payload_kg:
            fdm["inertia/pointmass-weight-lbs[0]"] = self.load.payload_kg / 0.45359237
        # property getters bound once: state() runs every step
        self._lat = node("position/lat-geod-deg").get_double_value
        self._lon = node("position/long-gc-deg").get_double_value
        self._h = node("position/h-sl-ft").get_double_value
        self._vel = [
            node(f"velocities/v-{a}-fps").get_double_value for a in ("north", "east", "down")
        ]
        self._euler = [node(f"attitude/{a}-rad").get_double_value for a in ("phi", "theta", "psi")]
        self._rates = [node(f"velocities/{a}-rad_sec").get_double_value for a in "pqr"]
        self._wind = [
            node(f"atmosphere/total-wind-{a}-fps").get_double_value
            for a in ("north", "east", "down")
        ]
        self._set_motor = [node(f"fcs/cmd{m}_ext_nd").set_double_value for m in MOTORS]
        self._set_terrain = node("position/terrain-elevation-asl-ft").set_double_value
        self._esc = [node(f"fcs/throttle-pos-norm[{i}]").get_double_value for i in range(4)]
        self._amps = [
            node(f"propulsion/engine[{i}]/current-amperes").get_double_value for i in range(4)
        ]
        self._wow = node("gear/wow").get_double_value
        # the forces other than gravity, body axes (FRD), and the mass: the specific force
        self._forces = [node(f"forces/fb{a}-total-lbs").get_double_value for a in "xyz"]
        self._mass = node("inertia/mass-slugs").get_double_value
        self._set_wind = [
            node(f"atmosphere/wind-{a}-fps").set_double_value for a in ("north", "east", "down")
        ]
        self._set_gust = [
            node(f"atmosphere/gust-{a}-fps").set_double_value for a in ("north", "east", "down")
        ]
        self._fresh = True

    # -------------------------------------------------------------- setup
    def reset(
        self, x: float, y: float, z: float, yaw: float, ground_m: float, motors: float, seed: int
    ) -> None:
        """Place the vehicle at rest at ENU (x, y, z), heading ``yaw`` (ENU, radians).

        The motors are spun up to ``motors`` before the start (0 for a start on the ground), so
        that a start in hover is a hover, not a drop while the propellers spin up. A vehicle reset
        after it has flown is loaded afresh first, so that every reset starts the same flight.
        """
        if not self._fresh or self._loaded != self._system:
            self._load()
        self._fresh = False
        self._ratio = 1.0
        if self.battery is not None:
            self.battery.reset(self.load.battery_soc)
            self._ratio = min(1.0, self.battery.voltage_v / self.motor_volts)
        f = self.fdm
        lat, lon = self.plane.to_geodetic(x, y)
        f["simulation/randomseed"] = int(seed) % (2**31 - 1)
        self._seed = int(seed)
        self._dryden = None
        self._wind_ref = (0.0, 0.0, 0.0)
        self._k = self.plane.scale(lat, z)
        f["ic/lat-geod-deg"] = lat
        f["ic/long-gc-deg"] = lon
        f["ic/terrain-elevation-ft"] = ground_m / FT
        f["ic/h-sl-ft"] = z / FT
        f["ic/psi-true-deg"] = math.degrees(euler_ned_from_enu(0.0, 0.0, yaw)[2]) % 360.0
        for k in ("u-fps", "v-fps", "w-fps", "p-rad_sec", "q-rad_sec", "r-rad_sec", "phi-deg",
                  "theta-deg"):  # fmt: skip
            f["ic/" + k] = 0.0
        f["fcs/throttle-cmd-norm"] = 0.0
        for i in range(4):
            f[f"propulsion/engine[{i}]/set-running"] = 1
        f.run_ic()
        if self.air_temperature_c is not None:  # JSBSim's offset, in rankine, to the air here
            f["atmosphere/delta-T"] = (self.air_temperature_c + 273.15) * 1.8 - f["atmosphere/T-R"]
        self.set_terrain(ground_m)
        if motors > 0:
            self._apply((motors, motors, motors, motors))
            for _ in range(int(0.5 / self.dt)):
                f.run()
            f.run_ic()  # back to the start, at rest, propellers spinning
        self.set_terrain(ground_m)
        # the commands in transit: what was applied at the start
        self._queue = deque([(motors,) * 4] * self.esc_delay_steps)

    def set_wind(self, enu_mps: tuple[float, float, float]) -> None:
        """The steady wind, (east, north, up) m/s, at the reference height above ground
        (``flightsim.turbulence``: it grows with height by a power law; :meth:`update_weather`)."""
        self._wind_ref = tuple(float(v) for v in enu_mps)
        self._write_wind(self._wind_ref)

    def _write_wind(self, enu) -> None:
        ke, kn = self._k  # local m/s → ground m/s
        north, east, down = ned_from_enu(*enu)
        self._set_wind[0](north / (kn * FT))
        self._set_wind[1](east / (ke * FT))
        self._set_wind[2](down / FT)

    def set_turbulence(self, severity: int, wind_20ft_mps: float) -> None:
        """Low-altitude Dryden turbulence (``flightsim.turbulence``, ours: JSBSim's own stays
        off) for a mean wind of ``wind_20ft_mps`` at 20 ft; ``severity`` 0: none, 1–7: on
        (below 1000 ft the model's intensity is set by the wind at 20 ft alone)."""
        self.fdm["atmosphere/turb-type"] = 0
        self._w20 = float(wind_20ft_mps)
        self._dryden = Dryden(self._seed, self.weather_every * self.dt) if severity > 0 else None
        if self._dryden is None:
            for g in self._set_gust:
                g(0.0)

    def update_weather(self, height_agl_m: float, s: State) -> None:
        """The mean wind at the vehicle's height above ground and the next turbulence sample
        (call every ``weather_every`` steps, ``WEATHER_HZ``)."""
        k = wind_factor(height_agl_m)
        e, n, u = self._wind_ref
        e, n = e * k, n * k
        self._write_wind((e, n, u))
        d = self._dryden
        if d is None:
            return
        air = math.sqrt((s.vx - e) ** 2 + (s.vy - n) ** 2 + (s.vz - u) ** 2)
        gu, gv, gw = d.step(height_agl_m, air, self._w20)
        speed = math.hypot(e, n)
        ce, cn = (e / speed, n / speed) if speed > 1e-6 else (1.0, 0.0)
        # u along the mean wind, v to its left, w up
        ge, gn = gu * ce - gv * cn, gu * cn + gv * ce
        north, east, down = ned_from_enu(ge, gn, gw)
        ke, kn = self._k
        self._set_gust[0](north / (kn * FT))
        self._set_gust[1](east / (ke * FT))
        self._set_gust[2](down / FT)

    def cosine_gust(self, rise_s: float, hold_s: float, magnitude_mps: float,
                    east: float, north: float, up: float) -> None:  # fmt: skip
        """Start a (1 − cos) gust now: ramps up over rise_s, holds hold_s, ramps down over rise_s.

        (east, north, up) is its direction (JSBSim normalises it) and ``magnitude_mps`` its
        speed, in the local frame: the vector they make is turned into ground m/s.
        """
        f = self.fdm
        ke, kn = self._k  # the local vector magnitude · direction, over the ground
        x, y, z = ned_from_enu(east / ke, north / kn, up)
        magnitude_mps *= math.sqrt(x * x + y * y + z * z) / (math.hypot(east, north, up) or 1.0)
        f["atmosphere/cosine-gust/startup-duration-sec"] = rise_s
        f["atmosphere/cosine-gust/steady-duration-sec"] = hold_s
        f["atmosphere/cosine-gust/end-duration-sec"] = rise_s
        f["atmosphere/cosine-gust/magnitude-ft_sec"] = magnitude_mps / FT
        f["atmosphere/cosine-gust/frame"] = 3  # JSBSim eGustFrame: 1 body, 2 wind, 3 local (NED)
        f["atmosphere/cosine-gust/X-velocity-ft_sec"] = x
        f["atmosphere/cosine-gust/Y-velocity-ft_sec"] = y
        f["atmosphere/cosine-gust/Z-velocity-ft_sec"] = z
        f["atmosphere/cosine-gust/start"] = 1

    # -------------------------------------------------------------- loop
    def set_motors(self, commands) -> None:
        """ESC inputs (FR, AL, FL, AR), each 0–1 (applied ``esc_delay_steps`` calls later)."""
        if self.esc_delay_steps:
            self._queue.append(tuple(commands))
            commands = self._queue.popleft()
        self._apply(commands)

    def _apply(self, commands) -> None:
        self._raw = commands
        fr, al, fl, ar = commands
        s = self._set_motor
        k = self._ratio
        if k < 1.0:  # the pack's sag: the motors see less voltage for the same command
            fr, al, fl, ar = fr * k, al * k, fl * k, ar * k
        s[0](fr)
        s[1](al)
        s[2](fl)
        s[3](ar)

    def set_terrain(self, ground_m: float) -> None:
        """The ground height (m) under the vehicle, for JSBSim's ground contact."""
        self._set_terrain(ground_m / FT)

    def step(self, draw: bool = True) -> bool:
        """Advance one step of ``dt`` and draw its energy from the pack (``draw``: False, the
        caller draws it with :meth:`draw`); False if JSBSim stopped."""
        ok = self.fdm.run()
        if draw and self.battery is not None:
            self.draw(1)
        return ok

    def motor_power_w(self) -> float:
        """The motors' electrical power now, W (what :meth:`step` draws from the pack)."""
        (e0, e1, e2, e3), (a0, a1, a2, a3) = self._esc, self._amps  # unrolled: every step
        w0, w1, w2, w3 = e0() * a0(), e1() * a1(), e2() * a2(), e3() * a3()
        p = (w0 if w0 > 0.0 else 0.0) + (w1 if w1 > 0.0 else 0.0)
        p += (w2 if w2 > 0.0 else 0.0) + (w3 if w3 > 0.0 else 0.0)
        return p * self.motor_volts

    def draw(self, steps: int, power_w: float | None = None) -> None:
        """Draw from the pack ``power_w`` (default: the motors' power now) held over ``steps``
        steps, and scale the held commands to its voltage."""
        b = self.battery
        if b is None:
            return
        v = b.step(self.motor_power_w() if power_w is None else power_w, steps)
        r = v / self.motor_volts
        if r < 1.0 or self._ratio < 1.0:
            self._ratio = r if r < 1.0 else 1.0
            if self.fcs is not None and self.fcs.engaged:
                self.fcs.set_ratio(self._ratio)  # the system's commands at the new voltage
            else:
                self._apply(self._raw)  # the held commands at the new voltage

    @property
    def pack_ratio(self) -> float:
        """The pack's voltage over the motors' (at most 1): the scale of the commands now."""
        return self._ratio

    def read_rates(self, s: State) -> None:
        """Write the body rates now into ``s`` (the rest of it is left as it was): what the
        rate loop acts on, every step."""
        p, q, r = self._rates
        s.p, s.q, s.r = p(), -q(), -r()

    def read_attitude(self, s: State) -> None:
        """Write the attitude now into ``s`` (the rest of it is left as it was)."""
        phi, theta, psi = self._euler
        s.roll, s.pitch, s.yaw = phi(), -theta(), wrap_pi(1.5707963267948966 - psi())

    def battery_state(self) -> tuple[float, float, float]:
        """(state of charge, terminal voltage V, current A) of the pack now (nan without one)."""
        b = self.battery
        if b is None:
            return math.nan, math.nan, math.nan
        return b.soc, b.voltage_v, b.current_a

    def state(self) -> State:
        """The true state now, in the project's frames."""
        lat, h = self._lat(), self._h() * FT
        x, y = self.plane.to_local(lat, self._lon())
        self._k = ke, kn = self.plane.scale(lat, h)  # the velocity through the map's Jacobian
        vn, ve, vd = self._vel
        phi, theta, psi = self._euler
        p, q, r = self._rates
        # frames.euler_enu_from_ned, enu_from_ned, flu_from_frd; the yaw is the true one (the
        # map keeps the local axes on true east and north: frames' docstring)
        yaw = 1.5707963267948966 - psi()
        return State(
            x, y, h, ve() * (ke * FT), vn() * (kn * FT), -vd() * FT,
            phi(), -theta(), math.atan2(math.sin(yaw), math.cos(yaw)), p(), -q(), -r(),
        )  # fmt: skip

    def specific_force(self) -> tuple[float, float, float]:
        """The true specific force at the centre of gravity (every force but gravity, over the
        mass: what an accelerometer there senses), FLU body axes, m/s², over the last step."""
        k = FT / self._mass()
        fx, fy, fz = self._forces
        return fx() * k, -fy() * k, -fz() * k

    def on_ground(self) -> bool:
        """Weight on wheels: a gear contact point touches the ground (JSBSim's ``gear/wow``)."""
        return self._wow() > 0.0

    def wind_enu(self) -> tuple[float, float, float]:
        """The total wind at the vehicle (steady, turbulence, gust), (east, north, up) m/s in
        the local frame (through the map's Jacobian, like the vehicle's velocity)."""
        wn, we, wd = self._wind
        e, n, u = enu_from_ned(wn(), we(), wd())
        ke, kn = self._k
        return e * (ke * FT), n * (kn * FT), u * FT

    def esc(self) -> tuple[float, float, float, float]:
        e = self._esc
        return e[0](), e[1](), e[2](), e[3]()
