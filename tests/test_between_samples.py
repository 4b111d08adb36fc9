"""The planned obstacle checks take the least distance along the curve, between its samples too:
a wall thinner than the samples' spacing, or a corner cut between two samples, is not missed."""

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from psoba.scene import load_scene
from validation.checks import _obstacle_checks
from validation.cli_text import thin_warning
from validation.polyline import polyline_minimum

WALL = """
name = "wall"
[terrain]
extent = [400.0, 200.0]
cell = 10.0
base = 0.0
[mission]
start = [20.0, 100.0, 10.0]
goal = [380.0, 100.0, 10.0]
[[buildings]]
name = "thin wall"
center = [200.03, 100.0]
size = [0.1, 400.0, 100.0]
[[no_fly]]
name = "cone"
center = [300.0, 40.0]
radius = 20.0
height = 60.0
shape = "cone"
"""


def _box(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)

    def d(p):
        q = np.maximum(lo - p, p - hi)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)

    return d


def test_a_wall_between_two_samples_is_found_inside():
    wall = _box([10.0, -50.0, 0.0], [10.1, 50.0, 100.0])
    pts = np.column_stack([np.arange(0.0, 30.0, 2.0) + 0.5, np.zeros(15), np.full(15, 5.0)])
    assert wall(pts).min() > 0.3  # every sample is clear of it
    m = polyline_minimum(wall, pts)
    assert -0.05 - 1e-9 <= m.value < -0.04  # inside, to the tolerance (the half-thickness)
    assert 10.0 < m.point[0] < 10.1 and m.index == 4 and 0.0 < m.frac < 1.0


def test_a_corner_cut_between_samples():
    # along x + y = 1 past the box's corner (0, 0), 0.71 m off it between two samples 5 m apart
    corner = _box([-10.0, -10.0, -10.0], [0.0, 0.0, 10.0])
    pts = np.array([[-1.75, 2.75, 0.0], [1.75, -0.75, 0.0]])
    sampled = corner(pts).min()
    m = polyline_minimum(corner, pts)
    assert sampled > 1.7 and abs(m.value - math.sqrt(0.5)) < 0.01, (sampled, m)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(*[st.floats(-30, 30)] * 3), min_size=2, max_size=12),
    st.floats(0.01, 0.5),
)
def test_no_point_of_the_polyline_is_nearer_than_the_minimum(vertices, tol):
    box = _box([-2.0, -1.0, -3.0], [2.0, 1.5, 0.5])
    pts = np.asarray(vertices, float)
    m = polyline_minimum(box, pts, tol=tol)
    dense = np.concatenate([np.linspace(a, b, 2001) for a, b in itertools.pairwise(pts)])
    # a value reached on the polyline (at the share frac of piece index) ...
    i = m.index
    on = pts[i] if m.frac == 0.0 else pts[i] + m.frac * (pts[i + 1] - pts[i])
    assert np.allclose(m.point, on, atol=1e-9) and abs(box(m.point[None])[0] - m.value) < 1e-9
    # ... and the least, to the tolerance: no dense sample is lower by more
    assert m.value <= box(dense).min() + tol + 1e-9


def test_the_planned_checks_see_a_thin_wall_and_the_summary_warns(write_scene):
    scene = load_scene(write_scene(WALL))
    straight = np.column_stack(
        [np.linspace(20.0, 380.0, 120), np.full(120, 100.0), np.full(120, 10.0)]
    )  # 3 m between samples, none inside the 0.1 m wall
    sampled = {c.id: c for c in _obstacle_checks("planned", scene, straight, None, 0.0)}
    between = {
        c.id: c for c in _obstacle_checks("planned", scene, straight, None, 0.0, between=True)
    }
    assert sampled["planned_building_distance"].passed  # the samples alone miss it
    b = between["planned_building_distance"]
    assert not b.passed and -0.05 - 1e-9 <= b.value < -0.04 and 200.0 < b.where[0] < 200.1
    # the cone's slanted side: the no-fly distance changes faster than 1 m a metre there, and
    # the search still gives the least distance a dense sampling finds
    climb = np.column_stack(
        [np.full(40, 300.0), np.linspace(0.0, 80.0, 40), np.linspace(5.0, 70.0, 40)]
    )
    nf = _obstacle_checks("planned", scene, climb, None, 0.0, between=True)[1]
    dense = np.column_stack(
        [np.full(40001, 300.0), np.linspace(0.0, 80.0, 40001), np.linspace(5.0, 70.0, 40001)]
    )
    least = scene.no_fly_distance(dense).min()
    assert nf.id == "planned_no_fly_distance" and least - 1e-9 <= nf.value <= least + 0.01
    text = thin_warning(scene)
    assert text.startswith("1 obstacle(s)") and "thin wall 0.1 m" in text


def test_no_warning_on_the_built_in_scenes():
    for name in ("paper", "real_dem"):
        assert thin_warning(load_scene(name)) is None


# ------------------------------------------------------------------ the terrain between samples
RIDGE = """
name = "ridge"
[terrain]
extent = [1200.0, 200.0]
cell = 10.0
base = 0.0
[mission]
start = [20.0, 100.0, 0.0]
goal = [1180.0, 100.0, 20.0]
[airspace]
min_clearance = 10.0
"""


def _ridge_scene(write_scene):
    from dataclasses import replace

    from psoba.terrain import Terrain

    sc = load_scene(write_scene(RIDGE))
    h = np.array(sc.terrain.heights_m)
    h[:, 60] = 60.0  # one node column (x = 600 m) 60 m high: a ridge 20 m wide at its foot
    return replace(sc, terrain=Terrain(h, sc.terrain.dx_m, sc.terrain.dy_m))


def test_a_ridge_between_two_samples_is_found(write_scene):
    from psoba.cost import CostModel
    from psoba.dense import checked_points

    sc = _ridge_scene(write_scene)
    # a straight line 20 m up, sampled every 31 m: no sample within 10 m of the crest
    line = np.column_stack([np.linspace(20.0, 1180.0, 38), np.full(38, 100.0), np.full(38, 20.0)])
    assert np.abs(line[:, 0] - 600.0).min() > 10.0
    assert sc.terrain.clearance(line).min() >= 10.0  # the samples alone see the plain only
    assert not CostModel(sc, 10).violations_on(line)
    pts = checked_points(line, sc)
    assert np.all(np.diff(pts[:, 0]) > 0)  # in order along the line, none twice
    assert {tuple(p) for p in line} <= {tuple(p) for p in pts}  # the samples are kept
    gx = np.round((pts[:, 0] - sc.terrain.x0_m) / sc.terrain.dx_m, 9)
    assert set(range(3, 118)) <= set(gx)  # every node line crossed is a point
    assert sc.terrain.clearance(pts).min() == -40.0  # on the crest's node line
    (v,) = CostModel(sc, 10).violations_on(pts)
    assert v.constraint.startswith("below the minimum clearance") and v.where_m[0] == 600.0


def test_the_planned_check_sees_the_ridge(write_scene):
    from dataclasses import replace

    from psoba.planner import PlanParams, plan
    from validation.checks import FlyLimits, plan_checks

    sc = _ridge_scene(write_scene)
    p = plan(sc, "ba", PlanParams(pop=6, iterations=2, n_nodes=8), rng=0)
    line = np.column_stack([np.linspace(20.0, 1180.0, 38), np.full(38, 100.0), np.full(38, 20.0)])
    by = {c.id: c for c in plan_checks(sc, replace(p, curve=line), FlyLimits())}
    c = by["planned_terrain_clearance"]
    assert not c.passed and c.value == -40.0 and c.where[0] == 600.0, c


def test_a_breach_at_a_few_points_is_not_called_zero_per_cent():
    from psoba.cost import Violation

    assert "under 0.1 % of the path" in str(Violation("inside a building", 3e-4, 0.2, (0, 0, 0)))
