"""The air a vehicle flies in: the standard atmosphere's troposphere, offset in temperature.

What an autopilot knows of the air: its (estimated) altitude and the temperature measured at
take-off, the standard lapse rate above it (ArduPilot's air-density ratio from baro and
temperature). It is JSBSim's own model (``FGStandardAtmosphere``) below 11 km: the ISA
temperature ``T0 − L·h`` at the geopotential height h plus a constant offset (JSBSim's
``atmosphere/delta-T``, which ``flightsim.vehicle`` sets so that the air at the take-off point has
the scene's temperature), the pressure hydrostatic in that air from 101325 Pa at sea level; a
test compares it with JSBSim's density. One ``pow`` a call: the position loop calls it at 100 Hz.

What a barometric altimeter reads in that air (:func:`pressure_height_m`): the height whose
pressure in the ISA is the pressure there. In the offset air p(h) = P0·(1 − L·h/(T0 + ΔT))^(g/RL)
(h geopotential); the ISA's p(H) = P0·(1 − L·H/T0)^(g/RL); equal pressures give, exactly,

    H = h·T0/(T0 + ΔT),

the closed form of the hydrostatic dH/dh = T_ISA(H)/(T_ISA(h) + ΔT) integrated from sea level
(no quadrature, no ``pow``). A height change is read scaled by T0/(T0 + ΔT), the altimeter's
cold-air error: ΔT = −10 K reads 3.6 % high (ICAO Doc 8168's rule of thumb: 4 % per 10 °C).
"""

from __future__ import annotations

T0_K = 288.15  # ISA sea-level temperature
P0_PA = 101325.0
LAPSE_K_M = 0.0065
R_AIR = 287.05287  # J/(kg·K), JSBSim's
G0 = 9.80665
EARTH_RADIUS_M = 6356766.0  # JSBSim's, for the geopotential height
TROPOPAUSE_M = 11000.0
_EXPONENT = G0 / (R_AIR * LAPSE_K_M)


def _geopotential(z_m: float) -> float:
    return z_m * EARTH_RADIUS_M / (EARTH_RADIUS_M + z_m)


def standard_temperature_k(z_m: float) -> float:
    """The ISA temperature at ``z_m`` (m above sea level), K."""
    return T0_K - LAPSE_K_M * _geopotential(z_m)


def temperature_offset_k(temperature_c: float | None, z_m: float) -> float:
    """The offset from the ISA that gives air of ``temperature_c`` at ``z_m``; 0 for None (the
    standard atmosphere itself)."""
    if temperature_c is None:
        return 0.0
    return temperature_c + 273.15 - standard_temperature_k(z_m)


def pressure_height_m(z_m: float, offset_k: float) -> float:
    """The height (m above sea level, geometric) an ISA altimeter reads for the static pressure
    at ``z_m`` in the ISA offset by ``offset_k`` (the module's docstring); ``z_m`` itself, exactly,
    for no offset."""
    if offset_k == 0.0:
        return z_m
    h = _geopotential(z_m) * T0_K / (T0_K + offset_k)
    return h * EARTH_RADIUS_M / (EARTH_RADIUS_M - h)


def density_kg_m3(z_m: float, offset_k: float = 0.0) -> float:
    """The air's density at ``z_m`` (m above sea level) in the ISA offset by ``offset_k``; above
    the troposphere (11 km) its top's (an estimate gone astray keeps the collective real)."""
    z_m = z_m if z_m < TROPOPAUSE_M else TROPOPAUSE_M
    t0 = T0_K + offset_k
    t = t0 - LAPSE_K_M * _geopotential(z_m)
    return P0_PA * (t / t0) ** _EXPONENT / (R_AIR * t)


def density_altitude_m(rho_kg_m3: float) -> float:
    """The height (m above sea level, geometric) at which the standard atmosphere has this
    density (the inverse of :func:`density_kg_m3` with no offset, below 11 km)."""
    rho0, n = P0_PA / (R_AIR * T0_K), _EXPONENT - 1.0
    h = T0_K / LAPSE_K_M * (1.0 - (rho_kg_m3 / rho0) ** (1.0 / n))  # geopotential
    return h * EARTH_RADIUS_M / (EARTH_RADIUS_M - h)
