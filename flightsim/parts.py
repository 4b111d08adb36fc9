"""The parts a flight is made of — a vehicle and a controller — and the default ones.

The seams follow RotorPy's ``simulate`` (a vehicle object stepped under a control, a controller
object that maps a state and the reference's flat outputs to motor commands), made stateful for
JSBSim: the vehicle keeps its own state and steps itself at a fixed ``dt``. ``fly`` (sim.py)
owns the loop and everything around it (wind, the terrain under the vehicle, the exits, the log):

    vehicle.state() ─► [sensors, estimator] ─► controller.step(estimate, point) ─► commands
         ▲                                                                            │
         └──────────────── vehicle.step() ◄── vehicle.set_motors(commands) ◄──────────┘

The estimate is the true state read after the previous step (no step of delay) for the sensor
profile ``ideal``; otherwise the navigation filter's (``flightsim.nav``), from sensors sampling
that state and the vehicle's ``specific_force()``.
Everything crossing these seams is in the project's frames (ENU metres, FLU body, radians).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from psoba.errors import InputError

from .controller import Controller, Gains, Limits, Plant
from .frames import TangentPlane
from .vehicle import Quadcopter
from .vehicles import DEFAULT_VEHICLE, Loadout, vehicle_spec

if TYPE_CHECKING:
    from psoba.scene import Scene

    from .controller import Diagnostics
    from .footprint import Footprint
    from .trajectory import ReferencePoint
    from .vehicle import State

DEFAULT_ORIGIN = (36.5, -84.0)  # latitude, longitude of synthetic scenes (any will do)


@runtime_checkable
class Vehicle(Protocol):
    """A simulated airframe at a fixed step ``dt`` (s).

    ``gear_m`` is the height of its centre of gravity above the ground when it stands on its legs;
    ``footprint`` its size (``flightsim.footprint.Footprint``: rotor radius, gear).
    """

    dt: float
    gear_m: float
    footprint: Footprint

    def reset(
        self, x: float, y: float, z: float, yaw: float, ground_m: float, motors: float, seed: int
    ) -> None:
        """At rest at (x, y, z) heading ``yaw``, the ground at ``ground_m``, the motors spun up to
        ``motors`` (0: off), the random processes (turbulence) seeded with ``seed``; nothing of an
        earlier flight is carried over (the same reset starts the same flight)."""

    def set_wind(self, enu_mps: tuple[float, float, float]) -> None:
        """The steady wind (east, north, up), m/s (at the reference height, where the vehicle
        has a wind profile: ``update_weather``, called by ``fly`` every ``weather_every`` steps
        with the height above ground, when the vehicle has one)."""

    def set_turbulence(self, severity: int, wind_20ft_mps: float) -> None:
        """Turbulence of ``severity`` 0–7 (0: none) for a wind of ``wind_20ft_mps`` at 20 ft."""

    def cosine_gust(
        self,
        rise_s: float,
        hold_s: float,
        magnitude_mps: float,
        east: float,
        north: float,
        up: float,
    ) -> None:
        """Start a (1 − cos) gust now, blowing along (east, north, up)."""

    def set_terrain(self, ground_m: float) -> None:
        """The ground height under the vehicle, m (its ground contact)."""

    def set_motors(self, commands: Sequence[float]) -> None:
        """The motor commands, held until the next call."""

    def step(self) -> object:
        """Advance by ``dt``."""

    def state(self) -> State:
        """The true state now."""

    def wind_enu(self) -> tuple[float, float, float]:
        """The total wind at the vehicle now (east, north, up), m/s."""

    def on_ground(self) -> bool:
        """Weight on wheels: its gear touches the ground."""


@runtime_checkable
class FlightController(Protocol):
    """A discrete controller run once every vehicle step ``dt`` (s).

    ``diagnostics`` holds what its last step did (setpoints, thrust, limits hit) for the log and
    the exit tests; ``hover_throttle`` is the motor command that holds a hover (the vehicle's
    spin-up before a start in the air: :func:`spin_up`).
    """

    dt: float
    diagnostics: Diagnostics

    @property
    def hover_throttle(self) -> float: ...

    def reset(self) -> None:
        """Forget the past: integrators, filters, decimation counters."""

    def step(self, state: State, ref: ReferencePoint) -> Sequence[float]:
        """The motor commands for this step, from a state (estimate) and the reference point."""


def scene_plane(scene: Scene) -> TangentPlane:
    """The map between local metres and JSBSim's geodetic position (``TangentPlane``) about the
    scene's local origin (its DEM's, or DEFAULT_ORIGIN if synthetic)."""
    t = scene.terrain
    if t.crs:
        from psoba.dem import local_to_lonlat

        ((lon, lat),) = local_to_lonlat(t, np.array([[0.0, 0.0]]))
        return TangentPlane(lat, lon)
    return TangentPlane(*DEFAULT_ORIGIN)


def scene_model(scene: Scene) -> str:
    """The model a scene's ``[vehicle]`` names, the F450 if it names none."""
    choice = getattr(scene, "vehicle", None)
    return DEFAULT_VEHICLE if choice is None or choice.model is None else choice.model


def scene_loadout(scene: Scene, vehicle: str | None = None) -> Loadout:
    """The vehicle a scene flies (its ``[vehicle]`` table), the F450 if it names none;
    ``vehicle`` names another model, flown with the scene's charge and, only if it is the
    scene's own model, the scene's payload (another vehicle carries none)."""
    choice = getattr(scene, "vehicle", None)
    own = scene_model(scene)
    try:  # the scene's own name (even "") is checked, with or without --vehicle
        own_spec = vehicle_spec(own)
    except InputError as exc:
        raise InputError(f"{scene.path or scene.name}: vehicle.model: {exc}") from None
    spec = vehicle_spec(vehicle) if vehicle else own_spec
    if choice is None:
        return Loadout(spec)
    payload = choice.payload_kg if spec.name == own else 0.0
    top = spec.max_payload_kg
    if isinstance(payload, (int, float)) and payload > top + 1e-9:  # named as the file has it
        carries = (
            f"{spec.name} carries no payload (its MTOW is its mass, {spec.mtow_kg:g} kg); give "
            "payload_kg = 0"
            if top <= 0
            else f"{spec.name} carries at most {top:g} kg (MTOW {spec.mtow_kg:g} kg, "
            f"{spec.mass_kg:g} kg empty); give payload_kg from 0 to {top:g}"
        )
        raise InputError(
            f"{scene.path or scene.name}: vehicle.payload_kg: {payload!r} kg is too much: "
            f"{carries} in [vehicle], or a larger model"
        )
    return Loadout(spec, payload, choice.battery_soc)


def make_vehicle(
    scene: Scene,
    rate_hz: float | None = None,
    verbose: bool = False,
    load: Loadout | None = None,
) -> Quadcopter:
    """The scene's vehicle (``load``, default :func:`scene_loadout`) placed through the scene's
    geodetic map (:func:`scene_plane`), stepped at ``rate_hz`` (None: the vehicle's own, ``VehicleSpec.rate_hz``), in
    the scene's air temperature (``[weather]``)."""
    return Quadcopter(
        scene_plane(scene), rate_hz, verbose=verbose, load=load or scene_loadout(scene),
        air_temperature_c=scene.weather.temperature_c,
    )  # fmt: skip


def default_controller(
    vehicle: Vehicle,
    plant: Plant | None = None,
    gains: Gains | None = None,
    limits: Limits | None = None,
) -> Controller:
    """The cascade designed for the vehicle (its identified plant at its take-off mass, its
    gains and limits: ``flightsim.vehicles``) at the vehicle's step, in the vehicle's air (its
    ``air_temperature_c``, where it has one); the F450's for a vehicle that names no spec."""
    load = getattr(vehicle, "load", None)
    if load is not None:
        plant = plant or load.plant
        gains = gains or load.spec.gains
        limits = limits or load.spec.limits
    air_c = getattr(vehicle, "air_temperature_c", None)
    return Controller(plant, gains, limits, dt=vehicle.dt, air_temperature_c=air_c)


def spin_up(controller: FlightController, z_m: float) -> float:
    """The motor command for a start in hover at ``z_m`` (m above sea level): the controller's
    hover throttle in the air there (``Controller.start_at``, where it has one)."""
    start_at = getattr(controller, "start_at", None)
    if start_at is not None:
        start_at(z_m)
    return controller.hover_throttle
