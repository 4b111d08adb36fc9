"""The frame conversions the flight uses, against hand-computed cases and scipy's rotations."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from flightsim.frames import (
    TangentPlane,
    attitude_enu,
    enu_from_ned,
    euler_enu_from_ned,
    euler_ned_from_enu,
    flu_from_frd,
    frd_from_flu,
    ned_from_enu,
)
from flightsim.vehicle import Quadcopter


def test_ned_and_enu_vectors():
    # 1 m/s north, 2 east, 3 down is 2 east, 1 north, −3 up
    assert enu_from_ned(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0)
    assert ned_from_enu(2.0, 1.0, -3.0) == (1.0, 2.0, 3.0)
    assert ned_from_enu(*enu_from_ned(-4.0, 0.5, 7.0)) == (-4.0, 0.5, 7.0)


def test_frd_and_flu_body_vectors():
    # a roll rate to the right (FRD p > 0) is a roll rate about FLU x with the same sign; pitching
    # nose up (FRD q > 0) is FLU q < 0; turning clockwise seen from above (FRD r > 0) is FLU r < 0
    assert flu_from_frd(0.1, 0.2, 0.3) == (0.1, -0.2, -0.3)
    assert frd_from_flu(*flu_from_frd(0.1, 0.2, 0.3)) == (0.1, 0.2, 0.3)


@pytest.mark.parametrize(
    ("ned", "enu"),
    [
        ((0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2)),  # heading north: ENU yaw 90°
        ((0.0, 0.0, math.pi / 2), (0.0, 0.0, 0.0)),  # heading east: yaw 0
        ((0.0, 0.0, math.pi), (0.0, 0.0, -math.pi / 2)),  # heading south: yaw −90°
        ((0.0, 0.0, -math.pi / 2), (0.0, 0.0, math.pi)),  # heading west: yaw 180°
        ((0.2, 0.1, 0.0), (0.2, -0.1, math.pi / 2)),  # right wing down, nose up
    ],
)
def test_euler_angles_hand_computed(ned, enu):
    assert euler_enu_from_ned(*ned) == pytest.approx(enu, abs=1e-15)
    back = euler_ned_from_enu(*enu)
    assert back[:2] == pytest.approx(ned[:2], abs=1e-15)
    assert math.remainder(back[2] - ned[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-15)


def test_body_axes_in_enu_hand_computed():
    # heading north, nose up by 0.1 rad: the nose points north and up
    r = attitude_enu(0.0, 0.1, 0.0)
    assert np.allclose(r.apply([1.0, 0.0, 0.0]), [[0.0, math.cos(0.1), math.sin(0.1)]], atol=1e-12)
    # heading north, right wing down by 0.2 rad: the left wing (FLU y) points west and up
    r = attitude_enu(0.2, 0.0, 0.0)
    assert np.allclose(r.apply([0.0, 1.0, 0.0]), [[-math.cos(0.2), 0.0, math.sin(0.2)]], atol=1e-12)
    # heading east, level: FLU is ENU
    assert np.allclose(attitude_enu(0.0, 0.0, math.pi / 2).as_matrix(), np.eye(3), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), st.floats(-math.pi, math.pi))
def test_scalar_euler_conversion_matches_the_rotation_composition(phi, theta, psi):
    roll, pitch, yaw = euler_enu_from_ned(phi, theta, psi)
    expect = attitude_enu(phi, theta, psi)
    got = Rotation.from_euler("ZYX", [[yaw, pitch, roll]])
    assert np.allclose(got.as_matrix(), expect.as_matrix(), atol=1e-12)
    again = attitude_enu(*euler_ned_from_enu(roll, pitch, yaw))
    assert np.allclose(again.as_matrix(), expect.as_matrix(), atol=1e-12)


def test_the_vehicle_reports_its_state_through_these_conversions():
    # JSBSim placed heading 30° east of north: ENU yaw 60°, level, at rest, where it was put
    q = Quadcopter(TangentPlane(36.5, -84.0))
    q.reset(12.0, -7.0, 300.0, math.radians(60.0), 200.0, 0.0, seed=0)
    s = q.state()
    assert q.fdm["attitude/psi-rad"] == pytest.approx(math.radians(30.0), abs=1e-9)
    assert s.yaw == pytest.approx(math.radians(60.0), abs=1e-9)
    assert (s.roll, s.pitch) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert (s.x, s.y, s.z) == pytest.approx((12.0, -7.0, 300.0), abs=1e-6)
    # a steady wind of 3 m/s from the south (blowing north) and 1 m/s up, through JSBSim and back
    # (JSBSim's wind over the ground: the local one over the map's scale, 300 m up, tests/test_geodesy)
    q.set_wind((0.0, 3.0, 1.0))
    k_n = q.plane.scale(36.5, 300.0)[1]
    assert q.fdm["atmosphere/wind-north-fps"] * 0.3048 == pytest.approx(3.0 / k_n)
    assert q.fdm["atmosphere/wind-down-fps"] * 0.3048 == pytest.approx(-1.0)
    q.set_turbulence(0, 0.0)
    q.step()
    assert q.wind_enu() == pytest.approx((0.0, 3.0, 1.0), abs=1e-9)


def test_tangent_plane_hand_computed_at_the_equator():
    tp = TangentPlane(0.0, 0.0)
    # at the equator the prime-vertical radius is the semi-major axis a, the meridian's a(1 − e²)
    assert tp.to_geodetic(6378137.0 * math.pi / 180, 0.0) == pytest.approx((0.0, 1.0))
    assert tp.to_geodetic(0.0, 6335439.327 * math.pi / 180) == pytest.approx((1.0, 0.0))
    # and from a reference offset in the local frame
    off = TangentPlane(10.0, 20.0, x0_m=100.0, y0_m=-50.0)
    assert off.to_geodetic(100.0, -50.0) == (10.0, 20.0)


@settings(max_examples=50, deadline=None)
@given(st.floats(-25000, 25000), st.floats(-25000, 25000), st.floats(-60, 60))
def test_tangent_plane_round_trip(x, y, lat0):
    # anywhere in a scene 50 km across
    tp = TangentPlane(lat0, 10.0)
    lat, lon = tp.to_geodetic(x, y)
    x2, y2 = tp.to_local(lat, lon)
    assert abs(x2 - x) < 1e-6 and abs(y2 - y) < 1e-6
    # one degree of latitude is 110.6 km at the equator to 111.7 km at the poles
    assert 110_500 < tp.m_per_rad_lat * math.pi / 180 < 111_700
