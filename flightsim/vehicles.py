"""Vehicles as data: each vehicle's JSBSim model, masses, pack, limits and controller design.

    spec = vehicle_spec("m300class")          # InputError listing the known ones otherwise
    load = Loadout(spec, payload_kg=1.0, battery_soc=1.0)

A :class:`VehicleSpec` holds what ``fly()`` and the checks read of a vehicle: where its JSBSim
model is (``root``: JSBSim's own folder for the bundled F450, this package's ``models/`` for
ours), its take-off mass without payload and the most payload it may carry (the maker's MTOW),
its battery (``flightsim.battery.PackSpec``), the maker's limits (speed, climb, descent, tilt,
rates, wind) and the cascade designed for it (``plant`` identified in JSBSim, ``gains`` from
``flightsim.tuning.design``; ``python -m flightsim.tuning --vehicle NAME`` reruns both and a
test compares). Sources of every figure: docs/design.md ("Vehicles").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path

from psoba.errors import InputError, require_numbers

from .battery import PackSpec
from .controller import Gains, Limits, Plant

MODELS_DIR = Path(__file__).resolve().parent / "models"  # our JSBSim aircraft and engines


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle: model, masses, pack, the maker's limits and its controller."""

    name: str
    description: str
    model: str  # the JSBSim aircraft's name
    root: str | None  # JSBSim's root folder (None: the jsbsim package's own)
    mass_kg: float  # take-off mass with its pack(s), no payload
    max_payload_kg: float
    gear_m: float  # CG above the ground when it stands on its gear
    pack: PackSpec
    max_speed_mps: float
    max_climb_mps: float
    max_descent_mps: float
    max_tilt_deg: float
    max_rate_deg_s: float
    max_yaw_rate_deg_s: float
    max_wind_mps: float
    plant: Plant
    gains: Gains
    limits: Limits = field(default_factory=Limits)
    sources: str = ""
    # the maker's service ceiling: the highest altitude above sea level it may fly at (m; inf
    # when none is published)
    service_ceiling_m: float = math.inf
    # the physics rate (Hz): the coarsest step at which halving it changes the tracking, the
    # step responses and the checks by less than benchmarks/flight_rate.py's tolerances, and the
    # lowest the vehicle may be flown at (docs/design.md, "The flight loop")
    rate_hz: float = 500.0

    def __post_init__(self) -> None:
        require_numbers(
            self,
            ["mass_kg", "gear_m", "rate_hz", "max_speed_mps", "max_climb_mps", "max_descent_mps",
             "max_tilt_deg", "max_rate_deg_s", "max_yaw_rate_deg_s", "max_wind_mps"],
            positive=True,
            label=f"vehicle {self.name}",
        )  # fmt: skip
        require_numbers(self, ["max_payload_kg"], label=f"vehicle {self.name}")
        if not self.service_ceiling_m > 0.0:  # inf: none published
            raise InputError(
                f"vehicle {self.name}: service_ceiling_m = {self.service_ceiling_m!r} is not a "
                "positive number of metres"
            )

    @property
    def mtow_kg(self) -> float:
        return self.mass_kg + self.max_payload_kg

    @property
    def jsbsim_root(self) -> str:
        if self.root is None:
            import jsbsim

            return jsbsim.get_default_root_dir()
        return self.root

    def limits_dict(self) -> dict[str, float]:
        return {
            "max_speed_mps": self.max_speed_mps,
            "max_climb_mps": self.max_climb_mps,
            "max_descent_mps": self.max_descent_mps,
            "max_tilt_deg": self.max_tilt_deg,
            "max_rate_deg_s": self.max_rate_deg_s,
            "max_yaw_rate_deg_s": self.max_yaw_rate_deg_s,
            "max_wind_mps": self.max_wind_mps,
        } | ({"service_ceiling_m": self.service_ceiling_m} if self.has_ceiling else {})

    @property
    def has_ceiling(self) -> bool:
        """Whether the maker publishes a service ceiling (``service_ceiling_m``)."""
        return math.isfinite(self.service_ceiling_m)


@dataclass(frozen=True)
class Loadout:
    """A vehicle as flown: its spec, the payload it carries and its pack's charge at take-off."""

    spec: VehicleSpec
    payload_kg: float = 0.0
    battery_soc: float = 1.0

    def __post_init__(self) -> None:
        require_numbers(self, ["payload_kg", "battery_soc"], label="vehicle")
        s = self.spec
        if self.payload_kg < 0 or self.payload_kg > s.max_payload_kg + 1e-9:
            raise InputError(
                f"vehicle payload_kg = {self.payload_kg!r} must be from 0 to "
                f"{s.max_payload_kg:g} kg for {s.name} (MTOW {s.mtow_kg:g} kg)"
            )
        if not 0 < self.battery_soc <= 1:
            raise InputError(f"vehicle battery_soc = {self.battery_soc!r} must be in (0, 1]")

    @property
    def mass_kg(self) -> float:
        return self.spec.mass_kg + self.payload_kg

    @property
    def plant(self) -> Plant:
        """The identified plant at this take-off mass (the controller's hover thrust)."""
        p = self.spec.plant
        return p if self.payload_kg == 0 else replace(p, mass_kg=round(self.mass_kg, 4))

    def report(self) -> dict:
        s = self.spec
        return {
            "model": s.name,
            "mass_kg": self.mass_kg,
            "empty_mass_kg": s.mass_kg,
            "payload_kg": self.payload_kg,
            "mtow_kg": s.mtow_kg,
            "battery_soc": self.battery_soc,
            "pack": {
                k: v for k, v in s.pack.as_dict().items() if k not in ("ocv_soc", "ocv_cell_v")
            },
            "limits": s.limits_dict(),
        }


LIPO_SOC = (0.0, 0.05, 0.1, 0.2, 0.5, 0.8, 0.9, 1.0)
# A 4S LiPo (4.2 V a cell full) for the F450: a 3300 mAh 14.8 V 35C pack of the kind its
# E305 propulsion set is sold for (e.g. Tattu 3300mAh 4S1P 35C: 3.3 Ah, 14.8 V nominal,
# 48.8 Wh); its mass is part of the bundled model's 1.4 kg.
F450_PACK = PackSpec(
    name="4S1P LiPo 3300 mAh 14.8 V",
    source="Tattu 3300mAh 4S1P 35C label figures (3.3 Ah, 14.8 V, 48.8 Wh); circuit estimated",
    cells=4,
    capacity_ah=3.3,
    r0_ohm=0.020,
    r1_ohm=0.012,
    c1_f=600.0,
    ocv_soc=LIPO_SOC,
    ocv_cell_v=(3.30, 3.55, 3.65, 3.72, 3.82, 3.98, 4.08, 4.20),
    mass_kg=0.34,
    esc_efficiency=0.92,
    avionics_w=5.0,
    surface_m2=0.023,  # a 136 x 43 x 33 mm brick
)
# Two TB60-class packs in parallel: 12S LiPo-HV (4.35 V a cell full), 2 × 5.935 Ah. Heat (both
# packs): 1000 J/(kg·K) over the pack's mass (cells are 900–1000: 913 in the Faraday
# Institution's BPX example of an NMC pouch cell), 10 W/(m²·K) to the air (PyBaMM's parameter
# sets' for a cell in still air). DJI's intelligent batteries do not let the motors start below
# 15 °C and warm themselves above it (DJI's app: "Battery temperature is below 15 degrees
# Celsius"); no TB60-specific figure was found: the M300 class's pack starts at 15 °C in
# colder air.
M300_PACK = PackSpec(
    name="2 x TB60-class 12S LiPo-HV 5935 mAh (548 Wh)",
    source="DJI TB60 figures (12S, 5935 mAh, 52.8 V full, 274 Wh, 1.35 kg each); circuit estimated",
    cells=12,
    capacity_ah=11.87,
    r0_ohm=0.020,
    r1_ohm=0.010,
    c1_f=2000.0,
    ocv_soc=LIPO_SOC,
    ocv_cell_v=(3.30, 3.55, 3.63, 3.72, 3.85, 4.08, 4.20, 4.35),
    mass_kg=2.7,
    esc_efficiency=0.95,
    avionics_w=40.0,
    surface_m2=0.12,  # two 1.35 kg bricks of about 0.06 m² each (estimated)
    preheat_c=15.0,  # DJI's packs warm themselves to 15 °C before the motors start
)

VEHICLES: dict[str, VehicleSpec] = {}


def _register(spec: VehicleSpec) -> None:
    VEHICLES[spec.name] = spec


_register(
    VehicleSpec(
        name="f450",
        description="JSBSim's bundled DJI F450 quadcopter (1.4 kg)",
        model="F450",
        root=None,
        mass_kg=1.4,
        max_payload_kg=0.0,  # the bundled model has no payload station
        gear_m=0.16,
        pack=F450_PACK,
        max_speed_mps=15.0,
        max_climb_mps=4.0,
        max_descent_mps=3.0,
        max_tilt_deg=35.0,
        max_rate_deg_s=220.0,
        max_yaw_rate_deg_s=120.0,
        max_wind_mps=10.0,
        plant=Plant(),
        gains=Gains(),
        limits=Limits(),
        sources="JSBSim's F450 files; PX4's default limits; the pack as named",
    )
)
_register(
    VehicleSpec(
        name="m300class",
        description="a 6.3 kg police quadcopter of the DJI Matrice 300 class (MTOW 9 kg)",
        model="m300class",
        root=str(MODELS_DIR),
        mass_kg=6.3,
        max_payload_kg=2.7,
        gear_m=0.305,
        pack=M300_PACK,
        max_speed_mps=23.0,
        max_climb_mps=6.0,
        max_descent_mps=5.0,
        max_tilt_deg=30.0,
        max_rate_deg_s=300.0,
        max_yaw_rate_deg_s=100.0,
        max_wind_mps=15.0,
        # python -m flightsim.tuning --vehicle m300class: "identified plant", "designed gains"
        plant=Plant(
            mass_kg=6.3,
            thrust_a_n=60.5494,
            thrust_b_n=1.5688,
            motor_tau_s=0.0081,
            delay_s=0.0088,
            k_roll=305.34,
            k_pitch=305.34,
            k_yaw=17.42,
            k_yaw_0=875.51,
            yaw_delay_s=0.00628,
        ),
        gains=Gains(
            rate_p=0.1177, rate_i=0.412, rate_d=0.00067, rate_yaw_p=0.1262, rate_yaw_i=0.0631
        ),
        limits=Limits(
            tilt_max_rad=math.radians(30.0),
            rate_max_rad_s=math.radians(300.0),
            yaw_rate_max_rad_s=math.radians(100.0),
            speed_max_mps=23.0,
            climb_max_mps=6.0,
            descent_max_mps=5.0,
        ),
        sources="DJI Matrice 300 RTK spec and Payload-SDK pages; drag, motor and inertia estimated",
        service_ceiling_m=5000.0,  # with its standard 2110 propellers
        # benchmarks/flight_rate.py: 200 Hz against 400 Hz within every tolerance. The 100 Hz
        # loops need a whole number of steps: at 250 Hz the position loop ran at 125 Hz on the
        # 100 Hz reference, and its 25 Hz beat shook the motors (6 % more energy)
        rate_hz=200.0,
    )
)
DEFAULT_VEHICLE = "f450"


def vehicle_spec(name: str) -> VehicleSpec:
    """The vehicle called ``name``; InputError naming the known ones otherwise."""
    spec = VEHICLES.get(name) if isinstance(name, str) else None
    if spec is None:
        raise InputError(f"unknown vehicle {name!r}; known vehicles: {', '.join(VEHICLES)}")
    return spec


@cache
def check_loads(name: str) -> None:
    """Load the vehicle's JSBSim model once; InputError (one line) if it does not load."""
    import jsbsim

    from .vehicle import _logger, new_fdm

    spec = vehicle_spec(name)
    _logger(False)
    try:
        new_fdm(spec)
    except (RuntimeError, jsbsim.BaseError) as exc:  # pragma: no cover - a broken install
        raise InputError(f"vehicle {name}: its JSBSim model does not load ({exc})") from None
