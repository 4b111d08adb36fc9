"""Dispersed flights: the conditions each one is flown under, drawn from stated distributions
around the run's weather, vehicle and sensors; and the robustness of a plan over them.

    d = Dispersion.around(wind, load, sensors="standard", seed=1)
    c = d.draw(k)                      # flight k's Conditions: the same for the same (seed, k)
    block = robustness(d, rows)        # report.json's "robustness" (validation.dispersions_stats)

Seeds: flight k's seed is ``SeedSequence(seed).spawn(N)[k]`` reduced to a 32-bit integer
(the same for any N > k: child k's spawn key is (k,)), and every draw of flight k comes from
``default_rng(that seed)``, in a fixed order. The flight's seed is all it takes to draw its
conditions again (``validate … --replay-dispersion k``).

The distributions (in words and numbers: :meth:`Dispersion.distributions`, report.json's
``robustness.distributions``; ``docs/design.md``, "Dispersions"):

    mean wind speed    Weibull, shape k = 2 (Rayleigh), its scale chosen so that its mean is the
                       nominal's horizontal speed at 10 m; a calm nominal (below 0.3 m/s, WMO's
                       Beaufort 0) disperses with a mean of 0.9 m/s (light air, Beaufort 1);
                       capped at 60 m/s, the scene's range
    wind direction     the nominal's (where the wind blows from) spread by a von Mises
                       distribution of concentration 8 (circular standard deviation 21°);
                       uniform over the compass for a calm nominal, which has none
    vertical wind      the nominal's
    turbulence         the nominal's severity; its wind at 20 ft the nominal's, scaled by the
                       drawn speed over the nominal speed when both are non-zero; a seed drawn
    gusts              the nominal's
    payload            triangular from 0 to the vehicle's largest payload, peaking at the
                       nominal payload (0 for a vehicle that carries none)
    state of charge    uniform from the nominal less 0.15 (at least 0.05 and the landing
                       reserve: a pack at or below it is refused before take-off) to the nominal
    sensors            the nominal profile mostly, sometimes a worse one (GNSS_MIX): rtk 80 %,
                       standard 15 %, degraded 5 %; standard 80 %, degraded 20 %; degraded and
                       ideal stay as they are; a sensor seed drawn
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from psoba.scene import Wind, scene_range

from .dispersions_stats import (  # noqa: F401  (the robustness of the flights, re-exported)
    PERCENTILES,
    conditions_words,
    flyable_interval,
    margin,
    percentiles,
    robustness,
    worst_words,
)

if TYPE_CHECKING:
    from flightsim.vehicles import Loadout

WEIBULL_SHAPE = 2.0  # k: Rayleigh, the usual fit of surface wind speeds
CALM_BELOW_MPS = 0.3  # a nominal mean wind below this is calm (Beaufort 0: 0–0.2 m/s)
CALM_MEAN_MPS = 0.9  # … and disperses with this mean (Beaufort 1, light air: 0.3–1.5 m/s)
DIRECTION_KAPPA = 8.0  # von Mises concentration around the nominal direction
SOC_SPREAD = 0.15  # the charge at take-off: uniform in [nominal − this, nominal]
SOC_FLOOR = 0.05
WIND_CAP_MPS = scene_range("wind.steady").high  # 60 m/s: every drawn wind stays in range
TURBULENCE_WIND_CAP_MPS = scene_range("wind.turbulence_wind").high
# the sensor profile a dispersed flight flies, by the nominal profile: {profile: probability}
GNSS_MIX: dict[str, dict[str, float]] = {
    "ideal": {"ideal": 1.0},
    "rtk": {"rtk": 0.80, "standard": 0.15, "degraded": 0.05},
    "standard": {"standard": 0.80, "degraded": 0.20},
    "degraded": {"degraded": 1.0},
}
SEED_BITS = 32


def flight_seed(seed: int, k: int) -> int:
    """Flight k's seed: ``SeedSequence(seed).spawn(N)[k]`` as a 32-bit integer, for any N > k."""
    child = np.random.SeedSequence(int(seed), spawn_key=(int(k),))
    return int(child.generate_state(1)[0])


def circular_sd_deg(kappa: float) -> float:
    """The circular standard deviation √(−2 ln R) of a von Mises distribution, in degrees
    (R = I1(κ)/I0(κ), its mean resultant length)."""
    from scipy.special import i0e, i1e

    r = float(i1e(kappa) / i0e(kappa))
    return math.degrees(math.sqrt(-2.0 * math.log(r)))


def _from_deg(east: float, north: float) -> float:
    """The compass bearing the air comes from (0 north, 90 east) of an air velocity."""
    return math.degrees(math.atan2(-east, -north)) % 360.0


@dataclass(frozen=True)
class Conditions:
    """What flight ``index`` of a run is flown under."""

    index: int
    seed: int
    wind: Wind
    payload_kg: float
    battery_soc: float
    turbulence_seed: int
    sensors: str
    sensor_seed: int

    def loadout(self, nominal: Loadout) -> Loadout:
        return replace(nominal, payload_kg=self.payload_kg, battery_soc=self.battery_soc)

    def as_dict(self) -> dict[str, Any]:
        e, n, u = self.wind.steady_mps
        speed = math.hypot(e, n)
        return {
            "wind_speed_mps": speed,
            "wind_from_deg": _from_deg(e, n) if speed > 0 else None,
            "wind_steady_mps": [e, n, u],
            "turbulence": self.wind.turbulence,
            "turbulence_wind_mps": self.wind.turbulence_wind_mps,
            "turbulence_seed": self.turbulence_seed,
            "payload_kg": self.payload_kg,
            "battery_soc": self.battery_soc,
            "sensors": self.sensors,
            "sensor_seed": self.sensor_seed,
        }

    def words(self) -> str:
        """The conditions in one line for people."""
        return conditions_words(self.as_dict())


@dataclass(frozen=True)
class Dispersion:
    """The distributions of one run's dispersed flights, around its nominal conditions."""

    wind: Wind
    load: Loadout
    sensors: str
    seed: int
    reserve: float = 0.0  # the landing reserve: a charge at or below it is not taken off with

    @classmethod
    def around(
        cls, wind: Wind, load: Loadout, sensors: str = "ideal", seed: int = 1, reserve: float = 0.0
    ):
        return cls(wind, load, sensors, int(seed), float(reserve))

    # ------------------------------------------------------------ the nominal's figures
    @property
    def nominal_speed_mps(self) -> float:
        return math.hypot(self.wind.steady_mps[0], self.wind.steady_mps[1])

    @property
    def calm(self) -> bool:
        return self.nominal_speed_mps < CALM_BELOW_MPS

    @property
    def mean_speed_mps(self) -> float:
        return CALM_MEAN_MPS if self.calm else self.nominal_speed_mps

    @property
    def weibull_scale_mps(self) -> float:
        return self.mean_speed_mps / math.gamma(1.0 + 1.0 / WEIBULL_SHAPE)

    @property
    def nominal_from_deg(self) -> float | None:
        return None if self.calm else _from_deg(*self.wind.steady_mps[:2])

    @property
    def soc_range(self) -> tuple[float, float]:
        hi = self.load.battery_soc
        return max(SOC_FLOOR, hi - SOC_SPREAD, self.reserve), hi

    @property
    def sensor_mix(self) -> dict[str, float]:
        return GNSS_MIX.get(self.sensors, {self.sensors: 1.0})

    # ------------------------------------------------------------ one flight's draws
    def draw(self, k: int) -> Conditions:
        """Flight k's conditions, drawn in a fixed order from ``default_rng(flight_seed)``."""
        seed = flight_seed(self.seed, k)
        rng = np.random.default_rng(seed)
        speed = min(self.weibull_scale_mps * float(rng.weibull(WEIBULL_SHAPE)), WIND_CAP_MPS)
        spread = float(rng.vonmises(0.0, DIRECTION_KAPPA))
        uniform = float(rng.uniform(0.0, 2.0 * math.pi))
        turbulence_seed = int(rng.integers(2**SEED_BITS))
        sensor_seed = int(rng.integers(2**SEED_BITS))
        payload_u = float(rng.uniform())
        soc_u = float(rng.uniform())
        sensor_u = float(rng.uniform())

        bearing = uniform if self.calm else math.radians(self.nominal_from_deg) + spread
        east, north = -speed * math.sin(bearing), -speed * math.cos(bearing)
        w = self.wind
        w20 = w.turbulence_wind_mps
        if w.turbulence and self.nominal_speed_mps > 0 and not self.calm:
            w20 = min(w20 * speed / self.nominal_speed_mps, TURBULENCE_WIND_CAP_MPS)
        wind = Wind((east, north, float(w.steady_mps[2])), w.turbulence, w20, w.gusts)
        top = self.load.spec.max_payload_kg
        payload = _triangular(payload_u, 0.0, self.load.payload_kg, top) if top > 0 else 0.0
        lo, hi = self.soc_range
        soc = lo + (hi - lo) * soc_u
        names, weights = zip(*self.sensor_mix.items(), strict=True)
        pick = int(np.searchsorted(np.cumsum(weights), sensor_u * sum(weights), side="right"))
        sensors = names[min(pick, len(names) - 1)]
        return Conditions(k, seed, wind, payload, soc, turbulence_seed, sensors, sensor_seed)

    # ------------------------------------------------------------ in words and numbers
    def distributions(self) -> dict[str, Any]:
        """What is drawn and how: report.json's ``robustness.distributions``."""
        w = self.wind
        lo, hi = self.soc_range
        top = self.load.spec.max_payload_kg
        direction: dict[str, Any]
        if self.calm:
            direction = {
                "distribution": "uniform",
                "low_deg": 0.0,
                "high_deg": 360.0,
                "rule": "the nominal is calm and gives no direction: uniform over the compass",
            }
        else:
            direction = {
                "distribution": "von Mises",
                "mean_from_deg": self.nominal_from_deg,
                "kappa": DIRECTION_KAPPA,
                "circular_sd_deg": circular_sd_deg(DIRECTION_KAPPA),
                "rule": "the bearing the wind blows from, spread around the nominal's",
            }
        return {
            "seeds": "flight k: SeedSequence(seed).spawn(N)[k] as a 32-bit integer; every draw "
            "of flight k from numpy default_rng(that integer), in a fixed order",
            "wind_speed": {
                "distribution": "Weibull",
                "shape_k": WEIBULL_SHAPE,
                "scale_mps": self.weibull_scale_mps,
                "mean_mps": self.mean_speed_mps,
                "nominal_mps": self.nominal_speed_mps,
                "cap_mps": WIND_CAP_MPS,
                "rule": "the mean wind at 10 m above ground; its mean is the nominal's horizontal "
                f"speed, or {CALM_MEAN_MPS:g} m/s (light air) for a calm nominal (below "
                f"{CALM_BELOW_MPS:g} m/s); capped at {WIND_CAP_MPS:g} m/s",
            },
            "wind_direction": direction,
            "vertical_wind_mps": float(w.steady_mps[2]),
            "turbulence": {
                "severity": w.turbulence,
                "turbulence_wind_mps": w.turbulence_wind_mps,
                "rule": "the nominal's severity; its wind at 20 ft the nominal's, scaled by the "
                "drawn over the nominal speed when both are non-zero; a 32-bit seed per flight",
            },
            "gusts": {"count": len(w.gusts), "rule": "the nominal's gusts, unchanged"},
            "payload_kg": {
                "distribution": "triangular" if top > 0 else "fixed",
                "low": 0.0,
                "mode": self.load.payload_kg,
                "high": top,
                "vehicle": self.load.spec.name,
                "rule": "from none to the vehicle's largest payload (its MTOW less its mass), "
                "peaking at the nominal payload",
            },
            "battery_soc": {
                "distribution": "uniform",
                "low": lo,
                "high": hi,
                "rule": f"from the nominal charge less {SOC_SPREAD:g} (at least {SOC_FLOOR:g}, and "
                f"above the {self.reserve:g} landing reserve, which no take-off is made at) to the "
                "nominal",
            },
            "sensors": {
                "distribution": "categorical",
                "nominal": self.sensors,
                "weights": dict(self.sensor_mix),
                "rule": "mostly the nominal profile, sometimes a worse GNSS; ideal and degraded "
                "stay as they are; a 32-bit sensor seed per flight",
            },
        }


def _triangular(u: float, lo: float, mode: float, hi: float) -> float:
    """The inverse CDF of the triangular distribution on [lo, hi] peaking at ``mode``."""
    if hi <= lo:
        return lo
    f = (mode - lo) / (hi - lo)
    if u < f:
        return lo + math.sqrt(u * (hi - lo) * (mode - lo))
    return hi - math.sqrt((1.0 - u) * (hi - lo) * (hi - mode))
