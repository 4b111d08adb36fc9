"""Frames and units at the JSBSim boundary, and nowhere else: one function per conversion.

Project: local ENU metres (x east, y north, z up), body axes FLU (forward, left, up), radians,
seconds. JSBSim: NED, body FRD (forward, right, down), feet, geodetic latitude/longitude.

Vectors. ENU ↔ NED swaps the first two components and negates the third (:func:`enu_from_ned`,
:func:`ned_from_enu`); FLU ↔ FRD negates the second and third (:func:`flu_from_frd`, its own
inverse). Velocities, winds, gust directions and body rates all go through these.

Attitude. With ZYX Euler angles (yaw ψ, pitch θ, roll φ) in each convention,
    R_ENU←FLU = R_ENU←NED · R_NED←FRD(ψ_n, θ_n, φ_n) · R_FRD←FLU,
where R_ENU←NED and R_FRD←FLU are half turns (about (1, 1, 0)/√2 and about x). It follows that
    φ = φ_n,   θ = −θ_n,   ψ = π/2 − ψ_n,
which :func:`euler_enu_from_ned` and :func:`euler_ned_from_enu` compute on scalars (the vehicle
calls them every step); :func:`attitude_enu` composes the rotation with scipy for logs and tests,
and the tests check the two agree.

Geodetic. Local ENU ↔ geodetic is an equirectangular map about a reference point (lat0, lon0)
at local (x0, y0): x = x0 + m_lon0 · (λ − λ0), y = y0 + m_lat0 · (φ − φ0), with m_lat0 = M(φ0)
and m_lon0 = N(φ0) · cos φ0 the WGS84 meridian and prime-vertical radii there (metres per radian
at sea level). A scene may be 50 km across, so the map is not taken as metric: 25 km north of the
reference a local metre east is 0.3 % off a ground metre, and at 5000 m up the Earth's arcs are
0.08 % longer than at sea level. What the simulator needs is that the local frame is
self-consistent: the local velocity is the time derivative of the local position. So the
vehicle's NED velocity goes through the map's Jacobian at the vehicle's latitude and height
(:meth:`TangentPlane.scale`): since φ̇ = v_n / (M(φ) + h) and λ̇ = v_e / ((N(φ) + h) · cos φ),

    ẋ = k_e · v_e,  ẏ = k_n · v_n,  ż = −v_d,
    k_e = m_lon0 / ((N(φ) + h) · cos φ),  k_n = m_lat0 / (M(φ) + h),

and winds and gusts given in the local frame go back through the inverse. The map keeps the
local axes on true east and north everywhere (lines of constant x are meridians, of constant y
parallels), so a heading needs no correction: the attitude stays the true one. Only the scales
of the two axes differ (k_e − k_n ≤ 0.3 % within 25 km), which turns the direction of a local
velocity from its true one by at most 1.5 mrad, a gain error of the plant the position loop
absorbs. The terrain under the vehicle is always looked up in the project's own local frame.
On a DEM grid turned from true north (its grid convergence) JSBSim's world is that grid taken as
if its axes were east and north; the scene's wind, given in true axes, is turned into the grid's
before it comes here (``psoba.scene_wind.wind_in_grid``). Longitude differences are taken the
short way round (within ±180°), so a flight across the antimeridian keeps a continuous x.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

FT = 0.3048  # metres per foot
LBF = 4.4482216152605  # newtons per pound-force
G = 9.80665  # m/s²

_A = 6378137.0
_E2 = 6.69437999014e-3

R_ENU_NED = Rotation.from_rotvec(math.pi * np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0))
R_FRD_FLU = Rotation.from_rotvec([math.pi, 0.0, 0.0])


def _radii(lat_rad: float) -> tuple[float, float]:
    """WGS84 (meridian radius M, prime-vertical radius N) at a geodetic latitude, metres."""
    w = 1.0 - _E2 * math.sin(lat_rad) ** 2
    n = _A / math.sqrt(w)
    return n * (1.0 - _E2) / w, n


class TangentPlane:
    """Local ENU metres ↔ geodetic degrees about a reference (lat0, lon0) at local (x0, y0):
    the equirectangular map of the module's docstring, exact both ways, and its Jacobian."""

    def __init__(
        self, lat0_deg: float, lon0_deg: float, x0_m: float = 0.0, y0_m: float = 0.0
    ) -> None:
        lat = math.radians(lat0_deg)
        m, n = _radii(lat)
        self.m_per_rad_lat = m  # meridian radius
        self.m_per_rad_lon = n * math.cos(lat)  # prime vertical · cos
        self.lat0, self.lon0, self.x0, self.y0 = lat0_deg, lon0_deg, x0_m, y0_m

    def to_geodetic(self, x_m: float, y_m: float) -> tuple[float, float]:
        lat = self.lat0 + math.degrees((y_m - self.y0) / self.m_per_rad_lat)
        lon = self.lon0 + math.degrees((x_m - self.x0) / self.m_per_rad_lon)
        return lat, lon

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        d = lon_deg - self.lon0  # the shorter way round: the reference may be across ±180°
        if d > 180.0:
            d -= 360.0
        elif d < -180.0:
            d += 360.0
        x = self.x0 + math.radians(d) * self.m_per_rad_lon
        y = self.y0 + math.radians(lat_deg - self.lat0) * self.m_per_rad_lat
        return x, y

    def scale(self, lat_deg: float, h_m: float) -> tuple[float, float]:
        """(k_e, k_n): local metres per ground metre east and north at geodetic latitude
        ``lat_deg`` and height ``h_m`` above the ellipsoid, the map's Jacobian: a velocity
        (v_e, v_n, v_u) over the ground is (k_e · v_e, k_n · v_n, v_u) in the local frame.
        A handful of float operations: the vehicle calls it on every read of its state."""
        lat = lat_deg * 0.017453292519943295
        w = 1.0 - _E2 * math.sin(lat) ** 2
        n = _A / math.sqrt(w)
        return (
            self.m_per_rad_lon / ((n + h_m) * math.cos(lat)),
            self.m_per_rad_lat / (n * (1.0 - _E2) / w + h_m),
        )


def enu_from_ned(north: float, east: float, down: float) -> tuple[float, float, float]:
    """A vector's (east, north, up) components from its (north, east, down) ones."""
    return east, north, -down


def ned_from_enu(east: float, north: float, up: float) -> tuple[float, float, float]:
    """A vector's (north, east, down) components from its (east, north, up) ones."""
    return north, east, -up


def flu_from_frd(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A body vector (or body rates) in FLU axes from FRD axes; the map is its own inverse."""
    return x, -y, -z


frd_from_flu = flu_from_frd


def euler_enu_from_ned(phi_n: float, theta_n: float, psi_n: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of the FLU body in ENU from JSBSim's (φ, θ, ψ) of the FRD body in NED.

    The yaw is wrapped to (−π, π].
    """
    return phi_n, -theta_n, wrap_pi(math.pi / 2 - psi_n)


def euler_ned_from_enu(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """JSBSim's (φ, θ, ψ) of the FRD body in NED from (roll, pitch, yaw) of the FLU body in ENU.

    Scalars or arrays; ψ is not wrapped (π/2 − yaw).
    """
    return roll, -pitch, math.pi / 2 - yaw


def attitude_enu(phi_n, theta_n, psi_n) -> Rotation:
    """R_ENU←FLU from JSBSim's Euler angles (arrays or scalars), composed with scipy."""
    r_ned_frd = Rotation.from_euler(
        "ZYX", np.column_stack([np.atleast_1d(psi_n), np.atleast_1d(theta_n), np.atleast_1d(phi_n)])
    )
    return R_ENU_NED * r_ned_frd * R_FRD_FLU


def wrap_pi(a: float) -> float:
    """Angle wrapped to (−π, π]."""
    return math.atan2(math.sin(a), math.cos(a))
