"""Terrain queries: bilinear heights, clearance, gradient and slope."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from psoba.errors import InputError
from psoba.terrain import Peak, Terrain, synthetic_terrain

# 3 columns (x = 0, 10, 20), 2 rows (y = 0 south, 5 north).
H = np.array([[0.0, 10.0, 20.0], [4.0, 30.0, 8.0]])


def terrain():
    return Terrain(H, dx_m=10.0, dy_m=5.0)


def test_height_at_nodes_is_the_grid():
    t = terrain()
    xy = np.array([[0, 0], [10, 0], [20, 0], [0, 5], [10, 5], [20, 5]], float)
    np.testing.assert_allclose(t.height(xy), [0, 10, 20, 4, 30, 8])


def test_height_hand_computed_bilinear():
    t = terrain()
    # Cell (0,0): h00=0, h10=10, h01=4, h11=30. At (2.5, 1.25): tx=0.25, ty=0.25
    # (1-.25)(1-.25)*0 + .25*.75*10 + .75*.25*4 + .25*.25*30 = 1.875 + 0.75 + 1.875 = 4.5
    assert t.height(np.array([[2.5, 1.25]]))[0] == pytest.approx(4.5)
    # Centre of cell (1,0): h00=10, h10=20, h01=30, h11=8 → mean 17
    assert t.height(np.array([[15.0, 2.5]]))[0] == pytest.approx(17.0)
    # Along the southern edge it is linear: halfway between 10 and 20
    assert t.height(np.array([[15.0, 0.0]]))[0] == pytest.approx(15.0)


def test_height_keeps_leading_shape_and_clamps_outside():
    t = terrain()
    pts = np.zeros((4, 7, 2))
    assert t.height(pts).shape == (4, 7)
    # Outside the grid, the edge value continues outward.
    assert t.height(np.array([[-50.0, -50.0]]))[0] == pytest.approx(0.0)
    assert t.height(np.array([[99.0, 2.5]]))[0] == pytest.approx(14.0)
    assert t.contains(np.array([[-1.0, 0.0], [20.0, 5.0], [20.01, 5.0]])).tolist() == [
        False,
        True,
        False,
    ]


def test_clearance_is_height_above_ground():
    t = terrain()
    p = np.array([[15.0, 2.5, 20.0], [15.0, 2.5, 10.0]])
    np.testing.assert_allclose(t.clearance(p), [3.0, -7.0])


def test_gradient_and_slope_of_an_inclined_plane():
    xs, ys = np.meshgrid(np.arange(6) * 2.0, np.arange(4) * 3.0)
    plane = 5.0 + 0.5 * xs - 0.25 * ys
    t = Terrain(plane, dx_m=2.0, dy_m=3.0)
    pts = np.random.default_rng(0).uniform([0, 0], [10, 9], size=(50, 2))
    np.testing.assert_allclose(t.gradient(pts), np.tile([0.5, -0.25], (50, 1)), atol=1e-12)
    np.testing.assert_allclose(t.slope(pts), math.atan(math.hypot(0.5, 0.25)), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(-1, 1),
    b=st.floats(-1, 1),
    c=st.floats(-100, 100),
    x=st.floats(0, 40),
    y=st.floats(0, 30),
)
def test_bilinear_reproduces_any_plane(a, b, c, x, y):
    xs, ys = np.meshgrid(np.arange(9) * 5.0, np.arange(7) * 5.0)
    t = Terrain(a * xs + b * ys + c, dx_m=5.0, dy_m=5.0)
    assert t.height(np.array([[x, y]]))[0] == pytest.approx(a * x + b * y + c, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(0, 20), y=st.floats(0, 5))
def test_bilinear_stays_within_its_cell_corners(x, y):
    t = terrain()
    h = t.height(np.array([[x, y]]))[0]
    assert H.min() - 1e-9 <= h <= H.max() + 1e-9


def test_grid_is_read_only_and_validated():
    t = terrain()
    with pytest.raises(ValueError):
        t.heights_m[0, 0] = 1.0
    with pytest.raises(InputError, match="NaN"):
        Terrain(np.array([[0.0, np.nan], [1.0, 2.0]]), 1.0, 1.0)
    with pytest.raises(InputError, match="spacing"):
        Terrain(H, dx_m=-1.0, dy_m=1.0)
    with pytest.raises(InputError, match="2 × 2"):
        Terrain(np.zeros((1, 5)), 1.0, 1.0)


def test_synthetic_terrain_peak_height_and_extent():
    t = synthetic_terrain((100.0, 80.0), 1.0, (Peak((40.0, 30.0), 25.0, (10.0, 8.0)),), base_m=2.0)
    assert t.bounds == (0.0, 0.0, 100.0, 80.0)
    assert t.height(np.array([[40.0, 30.0]]))[0] == pytest.approx(27.0)
    # one spread away along x: exp(-1)
    assert t.height(np.array([[50.0, 30.0]]))[0] == pytest.approx(2.0 + 25.0 * math.exp(-1.0))
    assert t.height(np.array([[0.0, 80.0]]))[0] == pytest.approx(2.0, abs=1e-6)


def test_height_and_slope_agree_with_height_and_gradient():
    rng = np.random.default_rng(9)
    t = Terrain(rng.uniform(0, 50, (7, 9)), dx_m=3.0, dy_m=4.0)
    pts = rng.uniform([-2, -2], [26, 26], size=(500, 2))
    h, s = t.height_and_slope(pts)
    g = t.gradient(pts)
    np.testing.assert_allclose(h, t.height(pts), atol=1e-12)
    np.testing.assert_allclose(s, np.hypot(g[:, 0], g[:, 1]), atol=1e-12)


def test_slope_bound_holds_and_the_needed_slopes_are_the_slopes():
    rng = np.random.default_rng(4)
    t = Terrain(rng.uniform(0, 80, (6, 8)), dx_m=2.0, dy_m=3.0, x0_m=5.0)
    xyz = np.column_stack([rng.uniform(0, 25, 2000), rng.uniform(-3, 18, 2000), np.zeros(2000)])
    h, s = t.height_and_slope(xyz)
    assert s.max() <= t.slope_bound and s.max() > 0.3 * t.slope_bound
    xyz[:, 2] = h + rng.uniform(-1, 30, len(h))
    reach = rng.uniform(0, 2, len(h))
    ground, clear, slope = t.clearance_and_slope(xyz, reach, 0.5)
    np.testing.assert_array_equal(ground, h)
    np.testing.assert_array_equal(clear, xyz[:, 2] - h)
    need = clear < 0.5 + reach * t.slope_bound
    assert 0 < need.sum() < len(need)
    np.testing.assert_array_equal(slope[need], s[need])
    assert not slope[~need].any()
    # where the slope was not taken, the clearance asked for is met whatever the slope
    assert np.all(0.5 + reach[~need] * s[~need] <= clear[~need])
