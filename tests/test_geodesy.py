"""The vehicle's local frame is self-consistent far from the geodetic origin: the velocity it
reports is the rate of the position it reports, and winds given locally come back the same."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flightsim.frames import FT, TangentPlane
from flightsim.vehicle import Quadcopter

A, E2 = 6378137.0, 6.69437999014e-3  # WGS84


def ecef(lat_deg, lon_deg, h):
    """Earth-centred Earth-fixed metres of a geodetic point (the textbook formula)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = A / math.sqrt(1 - E2 * math.sin(lat) ** 2)
    return np.array([
        (n + h) * math.cos(lat) * math.cos(lon),
        (n + h) * math.cos(lat) * math.sin(lon),
        (n * (1 - E2) + h) * math.sin(lat),
    ])  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(st.floats(-25000, 25000), st.floats(-25000, 25000), st.floats(0, 5000), st.floats(-60, 60))
def test_the_scale_is_the_maps_jacobian_against_ground_metres(x, y, h, lat0):
    # a short step along each local axis, measured in ground metres (through ECEF) at height h;
    # 1 m each way: the central difference's error (d/R)^2 is 1e-14, while ECEF's rounding over
    # 6.4e6 m is 1e-16 * 6.4e6 / 2 m = 3e-10 of the step (over 1 cm it reached the 1e-7 tolerance)
    tp = TangentPlane(lat0, 10.0)
    lat, _ = tp.to_geodetic(x, y)
    k_e, k_n = tp.scale(lat, h)
    d = 1.0
    for axis, k in ((0, k_e), (1, k_n)):
        step = [0.0, 0.0]
        step[axis] = d
        a = ecef(*tp.to_geodetic(x - step[0], y - step[1]), h)
        b = ecef(*tp.to_geodetic(x + step[0], y + step[1]), h)
        assert 2 * d / np.linalg.norm(b - a) == pytest.approx(k, rel=1e-7)


def test_the_scale_hand_computed():
    # at the equator the prime-vertical radius is a and the meridian's a(1 − e²)
    tp = TangentPlane(0.0, 0.0)
    assert tp.scale(0.0, 0.0) == pytest.approx((1.0, 1.0), abs=1e-15)
    assert tp.scale(0.0, 5000.0) == pytest.approx(
        (A / (A + 5000), A * (1 - E2) / (A * (1 - E2) + 5000)), rel=1e-12
    )
    # 20 km north of 36.5° N the parallels are shorter by tan φ · Δφ (and a little more: the
    # radii grow northward), which the map's east metres do not follow
    tp = TangentPlane(36.5, -84.0)
    k_e, k_n = tp.scale(tp.to_geodetic(0.0, 20000.0)[0], 0.0)
    assert k_e - k_n == pytest.approx(math.tan(math.radians(36.5)) * 20000 / 6.36e6, rel=0.02)


def _coast(x, y, z, v_enu, steps):
    """The motors off, JSBSim started at (x, y, z) with ground velocity ``v_enu``: the states
    read every step."""
    q = Quadcopter(TangentPlane(36.5, -84.0), battery=False)
    q.reset(x, y, z, 0.3, 0.0, 0.0, seed=1)
    f = q.fdm
    f["ic/ve-fps"], f["ic/vn-fps"], f["ic/vd-fps"] = v_enu[0] / FT, v_enu[1] / FT, -v_enu[2] / FT
    f.run_ic()
    rows = []
    for i in range(steps + 1):
        if i:
            q.step()
        s = q.state()
        rows.append((s.x, s.y, s.z, s.vx, s.vy, s.vz))
    return q, np.array(rows)


def test_the_reported_velocity_integrates_to_the_reported_displacement_far_from_the_origin():
    # 20 km north and 20 km east of the origin at 4000 m, 60 m/s east, 40 north, 5 up, 5 s:
    # there the map's own metres differ from the ground's by 0.17 % east and 0.07 % north
    q, r = _coast(20000.0, 20000.0, 4000.0, (60.0, 40.0, 5.0), 2500)
    pos, vel = r[:, :3], r[:, 3:]
    moved = pos[-1] - pos[0]
    flown = ((vel[1:] + vel[:-1]) / 2 * q.dt).sum(axis=0)  # the trapezoid: the steps are 2 ms
    size = np.linalg.norm(moved)
    assert size > 200.0
    assert np.abs(moved[:2] - flown[:2]).max() < 1e-6 * size  # the velocity unscaled: 2.9e-3
    assert np.linalg.norm(moved - flown) < 1e-5 * size  # up: JSBSim's own integration, 2e-6
    # and the velocity started where it was given, on the ground's metres times the map's scale
    k_e, k_n = q.plane.scale(*q.plane.to_geodetic(*pos[0, :2])[:1], pos[0, 2])
    assert vel[0] == pytest.approx((60.0 * k_e, 40.0 * k_n, 5.0), rel=1e-9)


def test_winds_given_locally_come_back_the_same_far_from_the_origin():
    q = Quadcopter(TangentPlane(36.5, -84.0), battery=False)
    q.reset(-20000.0, 20000.0, 4000.0, 0.0, 3900.0, 0.0, seed=1)
    s = q.state()
    k_e, k_n = q.plane.scale(q.fdm["position/lat-geod-deg"], s.z)
    assert abs(k_e - 1.0) > 1e-3  # far enough for the scales to matter
    q.set_wind((3.0, -2.0, 1.0))
    q.set_turbulence(0, 0.0)
    assert q.fdm["atmosphere/wind-east-fps"] * FT == pytest.approx(3.0 / k_e, rel=1e-9)
    assert q.fdm["atmosphere/wind-north-fps"] * FT == pytest.approx(-2.0 / k_n, rel=1e-9)
    assert q.fdm["atmosphere/wind-down-fps"] * FT == pytest.approx(-1.0, rel=1e-9)
    q.step()
    assert q.wind_enu() == pytest.approx((3.0, -2.0, 1.0), rel=1e-6)


def test_a_cosine_gust_given_locally_comes_back_the_same_far_from_the_origin():
    q = Quadcopter(TangentPlane(36.5, -84.0), battery=False)
    q.reset(20000.0, 20000.0, 4000.0, 0.0, 3900.0, 0.0, seed=1)
    q.state()
    q.cosine_gust(0.5, 2.0, 5.0, 3.0, 4.0, 0.0)  # 5 m/s toward (0.6, 0.8, 0), local
    for _ in range(round(1.0 / q.dt)):  # into its hold
        q.step()
    q.state()  # the map's scale where the vehicle is now (it falls 5 m meanwhile)
    # unscaled, it would come back 0.17 % off east
    assert q.wind_enu() == pytest.approx((3.0, 4.0, 0.0), rel=1e-5, abs=1e-9)
