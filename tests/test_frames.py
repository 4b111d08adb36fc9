"""The scalar frame conversions agree with scipy's composition of rotations."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from flightsim.frames import TangentPlane, attitude_enu, euler_enu_from_ned


@settings(max_examples=100, deadline=None)
@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), st.floats(-math.pi, math.pi))
def test_euler_conversion_matches_rotation_composition(phi, theta, psi):
    roll, pitch, yaw = euler_enu_from_ned(phi, theta, psi)
    expect = attitude_enu(phi, theta, psi)
    got = Rotation.from_euler("ZYX", [[yaw, pitch, roll]])
    assert np.allclose(got.as_matrix(), expect.as_matrix(), atol=1e-12)


def test_heading_north_is_ninety_degrees_in_enu():
    # JSBSim ψ = 0 (north): the FLU body's x axis points north, i.e. ENU +y.
    r = attitude_enu(0.0, 0.0, 0.0)
    assert np.allclose(r.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)
    assert np.allclose(r.apply([0.0, 0.0, 1.0]), [0.0, 0.0, 1.0], atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(-60, 60))
def test_tangent_plane_round_trip(x, y, lat0):
    tp = TangentPlane(lat0, 10.0)
    lat, lon = tp.to_geodetic(x, y)
    x2, y2 = tp.to_local(lat, lon)
    assert abs(x2 - x) < 1e-6 and abs(y2 - y) < 1e-6
    # one degree of latitude is about 111 km
    assert 110_000 < tp.m_per_rad_lat * math.pi / 180 < 112_000
