"""How a flight ends by the vehicle's size and control: touchdowns, collisions on the footprint,
ArduCopter's crash check (loss of control) and parachute check (a fall)."""

import math

import numpy as np
import pytest

from flightsim import exits
from flightsim.controller import Diagnostics, Limits
from flightsim.footprint import HighestTerrain, footprint_clearance, highest_terrain
from flightsim.parts import default_controller, make_vehicle
from flightsim.sim import ExitStatus, fly, fly_scene
from flightsim.trajectory import SpeedLimits, constant_speed_reference, timed_reference
from flightsim.vehicle import Quadcopter, State
from psoba.scene import Wind, load_scene
from psoba.terrain import Terrain
from validation.checks import FlyLimits, flight_checks

FP = Quadcopter.footprint
DEG = math.radians

# a hill whose east flank is a slope of 23° at x = 128 (height 20 m, spread 40 m, base 200 m)
HILL = """
name = "hill"
[terrain]
extent = [200.0, 200.0]
cell = 2.0
base = 200.0
[[terrain.peaks]]
center = [100.0, 100.0]
height = 20.0
spread = [40.0, 40.0]
[mission]
start = [128.0, 100.0, 20.0]
goal = [60.0, 100.0, 20.0]
"""
# a wall 60 m long, its west face at x = 100.0, and a flight north along it
WALL = """
name = "wall"
[terrain]
extent = [200.0, 200.0]
cell = 10.0
base = 200.0
[mission]
start = [99.0, 40.0, 20.0]
goal = [99.0, 160.0, 20.0]
[[buildings]]
name = "the wall"
center = [101.0, 100.0]
size = [2.0, 60.0, 60.0]
"""


def _state(x=0.0, z=100.0, roll=0.0, pitch=0.0, v=(0.0, 0.0, 0.0)):
    return State(x, 0.0, z, *v, roll, pitch, 0.0, 0.0, 0.0, 0.0)


# ------------------------------------------------------------------ the footprint
def test_the_f450_footprint_comes_from_jsbsim_files():
    # hubs at (±0.1651, ±0.1651) m: 0.467 m motor to motor; 9.4 in propellers
    assert FP.rotor_radius_m == pytest.approx(0.1651 * math.sqrt(2) + 9.4 * 0.0254 / 2)
    assert FP.rotor_radius_m == pytest.approx(0.353, abs=1e-3)
    assert FP.gear_drop_m == pytest.approx(0.1524) and FP.rotor_height_m == pytest.approx(0.025)
    assert FP.gear_radius_m == pytest.approx(math.hypot(0.1016, 0.1016))


def test_clearance_is_the_lowest_point_over_the_highest_terrain_within_the_rotors():
    # a plane rising at 70° to the east: across one rotor radius the ground rises 0.97 m
    slope = math.tan(DEG(70.0))
    x = np.arange(0.0, 21.0)
    terrain = Terrain(np.tile(slope * x, (21, 1)), 1.0, 1.0)
    pos = np.array([[10.0, 10.0, 10.0 * slope + 1.0]])
    top = highest_terrain(terrain, pos[:, :2], FP.rotor_radius_m)
    assert top[0] == pytest.approx(slope * (10.0 + FP.rotor_radius_m))
    level = footprint_clearance(FP, terrain, pos, np.zeros((1, 3)), np.array([slope * 10.0]))
    assert level[0] == pytest.approx(1.0 - FP.gear_drop_m - slope * FP.rotor_radius_m)
    assert level[0] < 0.0 < 1.0  # the centre is 1 m up, the uphill rotor in the slope
    # leaning 30°: the lowest point is a gear foot, deeper than level
    leaning = footprint_clearance(FP, terrain, pos, np.array([[DEG(30), 0.0, 0.0]]), [slope * 10])
    gear = FP.gear_drop_m * math.cos(DEG(30)) + FP.gear_radius_m * math.sin(DEG(30))
    assert leaning[0] == pytest.approx(1.0 - gear - slope * FP.rotor_radius_m)
    # the flight's one-point version gives the same heights
    hill = load_scene("paper").terrain
    pts = np.random.default_rng(3).uniform(-2.0, 102.0, (200, 2))
    one = HighestTerrain(hill, FP.rotor_radius_m)
    np.testing.assert_array_equal(
        highest_terrain(hill, pts, FP.rotor_radius_m), [one(*p) for p in pts.tolist()]
    )
    assert all(one(*p) - hill.height(p) <= one.rise_bound(*p) + 1e-12 for p in pts)


# ------------------------------------------------------------------ touchdowns
def _descent(write_scene, speed_mps):
    """Straight down onto the hill's 23° flank at ``speed_mps`` (the controller allowed that)."""
    sc = load_scene(write_scene(HILL))
    (x, y, _), ground = sc.mission.start_m, float(sc.terrain.height(np.array([128.0, 100.0])))
    assert math.degrees(float(sc.terrain.slope(np.array([x, y])))) == pytest.approx(23, abs=1)
    down = np.array([[x, y, ground + 8.0], [x, y, ground - 1.0]])
    vehicle = make_vehicle(sc)
    controller = default_controller(
        vehicle, limits=Limits(descent_max_mps=speed_mps, accel_down_max_mps2=6.0)
    )
    return fly(vehicle, controller, constant_speed_reference(down, speed_mps), sc, Wind(), 0)


def test_a_1_mps_landing_on_a_slope_is_not_a_crash(write_scene):
    log = _descent(write_scene, 1.0)
    assert not log.status.crashed and log.status is ExitStatus.COMPLETED, log.message
    assert "landed at the goal" in log.message
    assert -log.vel[-1, 2] == pytest.approx(1.0, abs=0.2)  # it came down at 1 m/s


def test_a_5_mps_touchdown_is_a_crash(write_scene):
    log = _descent(write_scene, 5.0)
    assert log.status is ExitStatus.CRASHED_TERRAIN, log.message
    assert "coming down at" in log.message
    assert -log.vel[-1, 2] == pytest.approx(5.0, abs=0.3)  # the step of the contact is logged
    # under the old rule (the centre within 0.1 m of the ground) it was still 0.1 m clear
    assert log.clearance[-1] > 0.1


def test_each_touchdown_rule():
    goal = (0.0, 0.0, 100.0)
    assert exits.touchdown(1.0, _state(v=(0, 0, -1.0)), goal, 2.0)[0] is ExitStatus.COMPLETED
    far = exits.touchdown(1.0, _state(x=10.0, v=(0, 0, -1.0)), goal, 2.0)
    assert far[0] is ExitStatus.LANDED and far[0].terminated and not far[0].crashed
    for s in (
        _state(v=(0, 0, -2.5)),  # too fast down
        _state(v=(2.5, 0, -0.5)),  # too fast sideways
        _state(roll=DEG(35), v=(0, 0, -0.5)),  # tipping over
    ):
        assert exits.touchdown(1.0, s, goal, 2.0)[0] is ExitStatus.CRASHED_TERRAIN
    # on a cliff: gently, level, at the goal, but where a vehicle on its gear tips over
    status, why = exits.touchdown(1.0, _state(v=(0, 0, -0.5)), goal, 2.0, slope_deg=72.0)
    assert status is ExitStatus.CRASHED_TERRAIN and "sloping 72°" in why
    assert exits.touchdown(1.0, _state(v=(0, 0, -0.5)), goal, 2.0, 25.0)[0] is ExitStatus.COMPLETED


# ------------------------------------------------------------------ buildings
def test_a_flight_whose_rotors_reach_a_building_is_a_collision(write_scene):
    sc = load_scene(write_scene(WALL))
    face = 100.0  # the wall's west face

    def past(gap_m):
        x = face - gap_m  # the centre gap_m from the face
        line = np.array([[x, 40.0, 220.0], [x, 160.0, 220.0]])
        return fly_scene(sc, timed_reference(line, SpeedLimits(cruise_mps=3.0)), Wind(), seed=0)

    # the centre 0.2 m from the wall: the rotor tips (0.35 m out) are 0.15 m into it
    hit = past(0.2)
    assert hit.status is ExitStatus.CRASHED_OBSTACLE and "the wall" in hit.message
    assert face - hit.pos[-1, 0] == pytest.approx(0.2, abs=0.05)
    # the centre 0.5 m from it: the tips are 0.15 m clear, and the check measures the tips
    clear = past(0.5)
    assert clear.status is ExitStatus.COMPLETED, clear.message
    (dist,) = [
        c for c in flight_checks(sc, clear, FlyLimits()) if c.id == "flown_building_distance"
    ]
    gap = face - clear.pos[np.abs(clear.pos[:, 1] - 100.0) < 30.0, 0]
    assert dist.value == pytest.approx(gap.min() - FP.rotor_radius_m, abs=1e-9)
    assert 0.1 < dist.value < 0.2


# ------------------------------------------------------------------ control
def test_the_thrust_vector_rule_scores_25_and_25_degrees_as_35():
    d = Diagnostics(roll_sp=DEG(25), pitch_sp=DEG(25))
    err = exits.thrust_angle_error(_state(), d)
    assert math.degrees(err) == pytest.approx(34.8, abs=0.1)  # acos(cos 25° cos 25°)
    assert math.degrees(err) > math.degrees(exits.CRASH_CHECK_ANGLE_DEVIATION_RAD) > 25.0
    # leaning 25° + 25° against a level target, still: ArduCopter's crash check after 2 s
    lost, s = exits.LossOfControl(), _state(roll=DEG(25), pitch=DEG(25))
    t = np.arange(0.0, 2.01, 0.02)
    out = [lost(float(tt), s, Diagnostics()) for tt in t]
    assert all(o is None for o in out[:-1]) and out[-1][0] is ExitStatus.LOST_CONTROL


def test_each_crash_check_condition_holds_the_count():
    d, tilted = Diagnostics(), _state(roll=DEG(40))
    cases = {
        "landed": dict(airborne=False),
        "fast": dict(s=_state(roll=DEG(40), v=(10.0, 0.0, 0.0))),
        "leaning 15° or less": dict(s=_state(roll=DEG(15)), d=Diagnostics(roll_sp=DEG(-20))),
        "thrust on target": dict(d=Diagnostics(roll_sp=DEG(40))),
    }
    for name, case in cases.items():
        lost = exits.LossOfControl()
        s, dd = case.get("s", tilted), case.get("d", d)
        out = [lost(k * 0.02, s, dd, case.get("airborne", True)) for k in range(200)]
        assert all(o is None for o in out), name
    # accelerating at 4 m/s² (from −4 to 4 m/s): the filtered acceleration holds it off
    lost = exits.LossOfControl()
    out = [lost(k * 0.02, _state(roll=DEG(40), v=(-4.0 + 0.08 * k, 0, 0)), d) for k in range(101)]
    assert all(o is None for o in out)
    assert lost.filtered_accel(2.02, _state(v=(4.08, 0, 0))) > exits.CRASH_CHECK_ACCEL_MAX_MPS2


def test_a_fall_is_the_parachute_check():
    fall, d = exits.Falling(), Diagnostics()
    sinking = [fall(k * 0.02, _state(v=(0, 0, -7.0)), d) for k in range(60)]
    assert all(o is None for o in sinking[:51]) and sinking[-1][0] is ExitStatus.FELL
    # 40° off its target and losing height: 1 s of count; climbing instead clears it
    fall, off = exits.Falling(), Diagnostics(roll_sp=DEG(40))
    out = [fall(k * 0.02, _state(z=100.0 - 0.05 * k), off) for k in range(60)]
    assert out[-1] is not None and out[-1][0] is ExitStatus.FELL
    assert all(o is None for o in out[:50])
    fall = exits.Falling()
    assert all(fall(k * 0.02, _state(z=100.0 + 0.05 * k), off) is None for k in range(200))
    assert ExitStatus.FELL.out_of_control and ExitStatus.LOST_CONTROL.out_of_control
    assert not ExitStatus.FELL.crashed and ExitStatus.FELL.terminated


class _MotorFails:
    """The default controller, but motor 0 (front right) stops at ``at_s``."""

    def __init__(self, inner, at_s):
        self.inner, self.at_k = inner, round(at_s / inner.dt)
        self.dt = inner.dt

    @property
    def diagnostics(self):
        return self.inner.diagnostics

    @property
    def hover_throttle(self):
        return self.inner.hover_throttle

    def reset(self):
        self.inner.reset()
        self.k = 0

    def step(self, state, ref):
        u = list(self.inner.step(state, ref))
        if self.k >= self.at_k:
            u[0] = 0.0
        self.k += 1
        return u


def test_a_motor_failure_ends_in_a_fall_and_a_hard_dash_does_not(write_scene):
    sc = load_scene(write_scene(WALL.split("[[buildings]]")[0]))
    line = np.array([[20.0, 20.0, 260.0], [180.0, 20.0, 260.0]])
    ref = timed_reference(line, SpeedLimits(cruise_mps=5.0))
    vehicle = make_vehicle(sc)
    log = fly(vehicle, _MotorFails(default_controller(vehicle), 5.0), ref, sc, Wind(), 0)
    assert log.status is ExitStatus.FELL and log.status.out_of_control, log.message
    assert 5.0 < log.duration_s < 7.0 and log.clearance[-1] > 30.0  # caught well up in the air
    # not ArduCopter's crash check: a falling vehicle is neither slow nor steady
    after = log.t > 5.5
    acc = np.linalg.norm(np.diff(log.vel, axis=0), axis=1) / np.diff(log.t)
    assert np.median(acc[after[1:]]) > exits.CRASH_CHECK_ACCEL_MAX_MPS2
    # a dash from rest to 12 m/s and back to rest, at once: at the 45° tilt limit, and in control
    dash = np.array([[20, 20, 240], [170, 20, 240]], float)
    hard = fly_scene(sc, constant_speed_reference(dash, 12.0), Wind(), seed=0)
    assert hard.tilt_limit_frac > 0.02 and math.degrees(hard.tilt.max()) > 40.0
    assert not hard.status.out_of_control and not hard.status.terminated, hard.message


# ------------------------------------------------------------------ the goal's allowance
LANDING = """
name = "landing"
[terrain]
extent = [400.0, 200.0]
cell = 2.0
base = 300.0
[mission]
start = [100.0, 100.0, 0.0]
goal = [300.0, 100.0, {goal_agl}]
[airspace]
min_clearance = 10.0
"""


def test_a_vehicle_may_end_low_anywhere_the_goal_check_accepts(write_scene):
    from validation.flown import flown_required_clearance

    d, a = 5.0, 2.5  # the flown clearance required, the goal's allowance (tolerance + 3σ)
    landing = load_scene(write_scene(LANDING.format(goal_agl=0.0)))
    # standing on its gear 1.2 m beside the goal (flat ground: a clearance of 0)
    on_gear = np.array([[301.2, 100.0, 300.0 + FP.gear_drop_m]])
    on = footprint_clearance(FP, landing.terrain, on_gear, np.zeros((1, 3)), np.array([300.0]))
    assert on[0] == pytest.approx(0.0)
    pad_only = flown_required_clearance(landing, on_gear, d, FP)[0]
    assert pad_only == pytest.approx(1.2 - FP.rotor_radius_m)  # the rotor radius's pad alone
    assert on[0] < pad_only  # judged too low on the pad of the rotor radius
    assert flown_required_clearance(landing, on_gear, d, FP, a)[0] == pytest.approx(0.0)
    # beyond the allowance the requirement climbs one metre per metre again
    far = np.array([[300.0 + a + 1.0, 100.0, 300.0 + FP.gear_drop_m]])
    assert flown_required_clearance(landing, far, d, FP, a)[0] == pytest.approx(1.0)
    # the start keeps the rotor radius's pad: the vehicle is placed there exactly
    beside_start = np.array([[101.2, 100.0, 300.0 + FP.gear_drop_m]])
    assert flown_required_clearance(landing, beside_start, d, FP, a)[0] == pytest.approx(
        1.2 - FP.rotor_radius_m
    )
    # a goal hovering 4 m up, below the 5 m required: ending 1 cm under it is within the allowance
    hover = load_scene(write_scene(LANDING.format(goal_agl=4.0)))
    under = np.array([[300.0, 100.0, 303.99]])
    low = footprint_clearance(FP, hover.terrain, under, np.zeros((1, 3)), np.array([300.0]))
    assert low[0] < flown_required_clearance(hover, under, d, FP)[0]
    assert low[0] >= flown_required_clearance(hover, under, d, FP, a)[0] + a - 0.011


SLOPE = """
name = "slope"
[terrain]
extent = [200.0, 200.0]
cell = 1.0
[[terrain.peaks]]
center = [20.0, 120.0]
height = 50.0
spread = [1000.0, 120.0]
[mission]
start = [20.0, 20.0, 0.0]
goal = [180.0, 170.0, 10.0]
cruise_speed = 5.0
[airspace]
ceiling_agl = 60.0
min_clearance = 2.0
[vehicle]
model = "m300class"
[sensors]
profile = "ideal"
"""


def test_a_take_off_from_a_slope_is_not_a_landing(write_scene):
    """Lifting off a 19° slope, the m300class's uphill rotor is within its radius of the ground
    after the centre has risen 0.5 m: the flight is airborne only once the footprint is clear."""
    from validation import pipeline

    sc = load_scene(write_scene(SLOPE))
    xy = np.array([[20.0, 19.5], [20.0, 20.5]])
    assert math.degrees(math.atan(abs(float(np.diff(sc.terrain.height(xy))[0])))) > 18.0
    o = pipeline.run(sc, "psoba", 1)
    assert o.log.status is ExitStatus.COMPLETED, o.log.message
    assert o.verdict == "flyable", [c.id for c in o.checks if not c.passed]
