"""The timed reference keeps every limit on its own samples; the take-off is rounded."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flightsim.path import ROUND_TOLERANCE_M, RoundedPath
from flightsim.trajectory import SpeedLimits, peaks, sampled_motion, timed_reference
from flightsim.vehicle import Quadcopter
from psoba.errors import InputError
from psoba.planner import plan
from psoba.scene import load_scene
from validation.pipeline import flight_path

TOL = 0.02  # every limit holds on the samples within 2 %


def assert_within_limits(ref, lim: SpeedLimits) -> None:
    """Speed, climb, descent, tangential and lateral acceleration and jerk of the sampled
    positions (finite differences, flightsim.trajectory.sampled_motion) within the limits."""
    got = peaks(ref)
    allowed = {
        "speed": lim.cruise_mps,
        "climb": lim.climb_mps,
        "descent": lim.descent_mps,
        "accel": lim.accel_mps2,
        "lateral": lim.lateral_accel_mps2,
        "jerk": lim.jerk_mps3,
    }
    over = {k: (got[k], v) for k, v in allowed.items() if got[k] > v * (1 + TOL)}
    assert not over, over


def assert_rest_to_rest(ref, polyline: np.ndarray) -> None:
    np.testing.assert_allclose(ref.pos[0], polyline[0], atol=1e-9)
    np.testing.assert_allclose(ref.pos[-1], polyline[-1], atol=1e-9)
    for a in (ref.vel, ref.acc):
        assert np.abs(a[[0, -1]]).max() < 1e-9


@pytest.fixture(scope="module", params=["paper", "real_dem"])
def builtin(request):
    scene = load_scene(request.param)
    p = plan(scene, "psoba", rng=1)  # validate's default seed
    return scene, flight_path(scene, p)


def test_the_references_of_both_builtin_plans_keep_every_limit(builtin):
    scene, path = builtin
    lim = SpeedLimits(cruise_mps=scene.mission.cruise_speed_mps)
    ref = timed_reference(path, lim)
    assert_within_limits(ref, lim)
    assert_rest_to_rest(ref, path)
    assert peaks(ref)["speed"] > 0.85 * lim.cruise_mps  # limited, not crawling
    # and the reference flown: from where the vehicle stands when the start is on the ground
    ground = float(scene.terrain.height(path[:1, :2])[0])
    if path[0, 2] - ground < 0.3:
        flown = ref.starting_at(ground + Quadcopter.gear_m)
        assert flown.pos[0, 2] == pytest.approx(ground + Quadcopter.gear_m)
        assert_within_limits(flown, lim)
        np.testing.assert_allclose(flown.pos[-1], path[-1], atol=1e-9)


def test_a_straight_line_speeds_up_to_cruise_within_the_acceleration_and_jerk_limits():
    line = np.array([[0.0, 0.0, 10.0], [100.0, 0.0, 10.0]])
    lim = SpeedLimits()
    ref = timed_reference(line, lim)
    got = peaks(ref)
    assert_within_limits(ref, lim)
    assert got["speed"] == pytest.approx(lim.cruise_mps, rel=1e-3)
    assert got["accel"] == pytest.approx(lim.accel_mps2, rel=TOL)
    assert got["lateral"] < 1e-6 and np.abs(ref.pos[:, 1:] - line[0, 1:]).max() < 1e-9


@st.composite
def polylines(draw):
    """Random smooth-ish polylines: 2–7 points, segments 0.5–60 m, turns up to 100°, climbs
    and descents up to 60°, the first leg sometimes vertical (a take-off)."""
    n = draw(st.integers(2, 7))
    heading = draw(st.floats(-math.pi, math.pi))
    pts = [np.array([draw(st.floats(-100, 100)), draw(st.floats(-100, 100)), 0.0])]
    if draw(st.booleans()):
        pts.append(pts[0] + [0.0, 0.0, draw(st.floats(0.2, 5.0))])
    for _ in range(n - 1):
        heading += math.radians(draw(st.floats(-100, 100)))
        pitch = math.radians(draw(st.floats(-60, 60)))
        step = draw(st.floats(0.5, 60.0))
        d = [
            math.cos(pitch) * math.cos(heading),
            math.cos(pitch) * math.sin(heading),
            math.sin(pitch),
        ]
        pts.append(pts[-1] + step * np.array(d))
    return np.array(pts)


limits = st.builds(
    SpeedLimits,
    cruise_mps=st.floats(1.0, 15.0),
    climb_mps=st.floats(0.5, 5.0),
    descent_mps=st.floats(0.5, 4.0),
    accel_mps2=st.floats(0.5, 4.0),
    lateral_accel_mps2=st.floats(1.0, 5.0),
    jerk_mps3=st.floats(1.0, 10.0),
)


@settings(max_examples=40, deadline=None)
@given(polylines(), limits)
def test_random_polylines_keep_every_limit(polyline, lim):
    ref = timed_reference(polyline, lim)
    assert_within_limits(ref, lim)
    assert_rest_to_rest(ref, polyline)


def test_the_take_off_leaves_vertically_and_is_blended_into_the_cruise():
    stand = 0.16  # a CG on the gear, the take-off point 0.5 m up, the plan heading away at 10°
    corner = np.array([[0.0, 0.0, stand], [0.0, 0.0, 0.5], [30.0, 0.0, 0.5 + 30 * math.tan(0.17)]])
    lim = SpeedLimits(cruise_mps=5.0)
    ref = timed_reference(corner, lim)
    assert_within_limits(ref, lim)
    low = ref.pos[:, 2] < stand + 0.05
    assert np.abs(ref.pos[low, 0]).max() < 1e-4  # the first 5 cm straight up
    # the corner is rounded: the path misses the corner point, by no more than the tolerance,
    # and everywhere it turns at a finite rate (a corner would be one sharp bend)
    miss = np.linalg.norm(ref.curve - corner[1], axis=1).min()
    assert 0.005 < miss <= ROUND_TOLERANCE_M
    path = RoundedPath(corner)
    u = np.linspace(0.0, path.length, 20001)
    _, d1, d2 = path(u, 2)
    kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3
    assert kappa.max() < 10.0 and kappa[0] < 1e-12  # leaves the ground straight
    # the old reference's corner asked for 14.7 m/s² and 716 m/s³: the samples say how much now
    m = sampled_motion(ref.pos, ref.dt_s)
    assert np.hypot(m["accel"], m["lateral"]).max() < math.hypot(2.0, 3.0) * (1 + TOL)


def test_the_rounded_path_is_the_polyline_away_from_its_corners_and_is_smooth():
    pts = np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 0.0], [40.0, 40.0, 10.0], [0.0, 40.0, 10.0]])
    path = RoundedPath(pts)
    u = np.linspace(0.0, path.length, 400_001)
    q, d1, d2, d3 = path(u, 3)
    h = u[1] - u[0]
    for lower, higher in ((q, d1), (d1, d2), (d2, d3)):  # each derivative is the next one's
        np.testing.assert_allclose(np.gradient(lower, h, axis=0)[2:-2], higher[2:-2], atol=1e-4)
    np.testing.assert_allclose(q[[0, -1]], pts[[0, -1]], atol=1e-12)
    # far from a corner (more than the largest blend), the curve is the polyline itself
    far = (np.abs(u[:, None] - path.at[None, :]) > path.width.max()).all(axis=1)
    on_first = far & (u < 40.0)
    np.testing.assert_allclose(q[on_first, 1:], 0.0, atol=1e-12)
    for corner in pts[1:-1]:
        assert 0.0 < np.linalg.norm(q - corner, axis=1).min() <= ROUND_TOLERANCE_M + 1e-6


def test_starting_at_rebuilds_the_reference_from_where_the_vehicle_stands():
    leg = np.array([[5.0, 5.0, 100.0], [5.0, 5.0, 100.1], [5.0, 5.0, 100.5], [25.0, 5.0, 102.0]])
    ref = timed_reference(leg, SpeedLimits(cruise_mps=4.0))
    flown = ref.starting_at(100.16)
    np.testing.assert_allclose(flown.pos[0], [5.0, 5.0, 100.16])
    np.testing.assert_allclose(flown.source, [[5.0, 5.0, 100.16], *leg[2:]])
    assert flown.limits is ref.limits and flown.pos[:, 2].min() >= 100.16 - 1e-9
    assert ref.starting_at(99.0) is ref  # already that high


def test_a_landing_descends_its_last_metres_at_the_landing_speed():
    # it came down at the 2 m/s descent, the touchdown crash limit itself
    from flightsim.trajectory import LAND_MPS, LAND_SLOW_M

    path = np.array([[0.0, 0.0, 30.0], [60.0, 0.0, 30.0], [60.0, 0.0, 0.0]])
    for land, top in ((None, 2.0), (LAND_MPS, LAND_MPS)):
        ref = timed_reference(path, SpeedLimits(cruise_mps=5.0, land_mps=land))
        low = ref.pos[:, 2] < LAND_SLOW_M - 0.5
        sink = -ref.vel[low, 2]
        assert sink.max() == pytest.approx(top, abs=0.05), (land, sink.max())
    with pytest.raises(InputError):
        SpeedLimits(land_mps=-1.0)
