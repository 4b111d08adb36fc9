"""A gates file's [limits] stricter than the scene's are what the plan is made to: a plan to the
scene's 120 m ceiling judged against a 50 m one can only fail, and replanning from the scene's
limits could never reach the gate's."""

from dataclasses import replace

import pytest

from psoba.planner import PlanParams
from psoba.scene import load_scene
from validation.checks import FlyLimits
from validation.pipeline import run
from validation.replan import planned_with

HILL = """
name = "hill"
[terrain]
extent = [1200.0, 600.0]
cell = 10.0
base = 0.0
[[terrain.peaks]]
center = [600.0, 300.0]
height = 60.0
spread = [80.0, 200.0]
[mission]
start = [100.0, 300.0, 0.0]
goal = [1100.0, 300.0, 0.0]
cruise_speed = 10.0
[airspace]
ceiling_agl = 120.0
min_clearance = 10.0
[sensors]
profile = "ideal"
"""
FEW = PlanParams(pop=20, iterations=20)


def test_the_limits_the_checks_keep_by_default_leave_the_plan_as_it_was(write_scene):
    scene = load_scene(write_scene(HILL))
    for params in (FEW, PlanParams(constraints="soft")):
        s, p = planned_with(scene, params, FlyLimits())
        assert s is scene and p is params  # the same inputs: the same plan, bit for bit
    # looser than the scene's and the planner's: kept as they were
    loose = FlyLimits(ceiling_agl_m=500.0, min_clearance_m=2.0, max_turn_deg=90.0)
    assert planned_with(scene, FEW, loose) == (scene, FEW)


def test_stricter_limits_are_planned_with(write_scene):
    scene = load_scene(write_scene(HILL))
    lim = FlyLimits(
        ceiling_agl_m=50.0, min_clearance_m=20.0, max_turn_deg=40.0, max_pitch_deg=12.0,
        min_segment_m=3.0, obstacle_margin_m=4.0,
    )  # fmt: skip
    s, p = planned_with(scene, FEW, lim)
    assert (s.airspace.ceiling_agl_m, s.airspace.min_clearance_m) == (50.0, 20.0)
    # the take-off and landing points raised to the larger clearance, as replanning raises them
    assert s.mission.takeoff_m[2] == pytest.approx(scene.mission.start_m[2] + 20.0, abs=1e-6)
    c = p.cost
    assert (c.max_turn_deg, c.max_pitch_deg, c.min_segment_m) == (40.0, 12.0, 3.0)
    assert p.margin_m == 4.0 and replace(p, cost=FEW.cost, obstacle_margin_m=None) == FEW


@pytest.mark.parametrize(
    "limit, check",
    [
        ({"ceiling_agl_m": 50.0}, "planned_ceiling"),
        ({"min_clearance_m": 30.0}, "planned_terrain_clearance"),
        ({"max_pitch_deg": 10.0}, "path_pitch"),
    ],
)
def test_a_gates_limit_stricter_than_the_scenes_is_met_by_the_plan(write_scene, limit, check):
    scene = load_scene(write_scene(HILL))
    o = run(scene, "psoba", 1, FEW, limits=FlyLimits(**limit))
    c = {c.id: c for c in o.checks}[check]
    assert c.passed and c.limit == next(iter(limit.values())), c
    assert o.plan.feasible


def test_ends_in_the_air_under_a_larger_clearance_are_flown_from_and_to(write_scene):
    """A start and goal 15 m up, planned with a gates file's 30 m clearance: the plan's ends are
    raised to it, and the flight climbs from the start to them and comes down to the goal."""
    from validation.pipeline import flight_path

    text = HILL.replace("start = [100.0, 300.0, 0.0]", "start = [100.0, 300.0, 15.0]")
    scene = load_scene(
        write_scene(text.replace("goal = [1100.0, 300.0, 0.0]", "goal = [1100.0, 300.0, 15.0]"))
    )
    o = run(scene, "psoba", 1, FEW, limits=FlyLimits(min_clearance_m=30.0))
    m = scene.mission
    assert o.plan.curve[0][2] == pytest.approx(m.start_m[2] + 15.0, abs=1e-6)  # raised to 30 m
    path = flight_path(scene, o.plan)
    assert tuple(path[0]) == m.start_m and tuple(path[-1]) == m.goal_m
    by = {c.id: c for c in o.checks}
    assert by["goal_reached"].passed and by["flown_terrain_clearance"].passed, by["goal_reached"]
    assert abs(o.log.pos[0][2] - m.start_m[2]) < 0.1  # flown from the start itself
