"""Flying in JSBSim: hover, steps, tracking, unflyable paths, outcomes, parts, bad input."""

import math

import numpy as np
import pytest

from flightsim import exits
from flightsim.controller import Controller, Diagnostics, Gains, Plant
from flightsim.frames import G, TangentPlane
from flightsim.parts import FlightController, Vehicle, default_controller, make_vehicle
from flightsim.sim import LIFT_OFF_M, ExitStatus, FlightConfig, fly, fly_scene
from flightsim.trajectory import (
    ReferencePoint,
    SpeedLimits,
    constant_speed_reference,
    cross_track,
    timed_reference,
)
from flightsim.tuning import jsbsim_steps
from flightsim.vehicle import Quadcopter, State
from psoba.errors import InputError
from psoba.geometry import box_table, first_box_hit
from psoba.planner import plan
from psoba.scene import Wind, load_scene

FLAT = """
name = "flat"
[terrain]
extent = [400.0, 400.0]
cell = 10.0
base = 200.0
[mission]
start = [20.0, 20.0, 20.0]
goal = [380.0, 380.0, 20.0]
[[buildings]]
name = "tower"
center = [200.0, 200.0]
size = [20.0, 20.0, 60.0]
"""


@pytest.fixture(scope="module")
def paper_plan():
    return plan(load_scene("paper"), "psoba", rng=7)


def test_hover_holds_position_within_10_cm():
    q = Quadcopter(TangentPlane(36.5, -84.0))
    c = Controller(dt=q.dt)
    q.reset(0.0, 0.0, 300.0, 0.3, 200.0, c.plant.hover_throttle, seed=0)
    q.set_turbulence(0, 0.0)
    ref = ReferencePoint((0.0, 0.0, 300.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.3)
    worst = 0.0
    for _ in range(round(10.0 / q.dt)):
        s = q.state()
        q.set_motors(c.step(s, ref))
        q.step()
        worst = max(worst, math.dist((s.x, s.y, s.z), (0.0, 0.0, 300.0)))
    assert worst < 0.1


def test_steps_overshoot_under_10_percent_and_settle_within_3_s():
    figures = jsbsim_steps(Plant(), Gains())
    for name, f in figures.items():
        assert f["overshoot_pct"] < 10.0, (name, f)
        assert f["settling_s"] <= 3.0, (name, f)


def test_tracks_a_planned_path_at_5_mps_calm_and_in_moderate_turbulence(paper_plan):
    ref = timed_reference(paper_plan.curve, SpeedLimits(cruise_mps=5.0))
    sc = load_scene("paper")
    calm = fly_scene(sc, ref, Wind(), seed=1)
    assert calm.status is ExitStatus.COMPLETED, calm.message
    e = cross_track(ref, calm.pos)
    assert np.sqrt(np.mean(e**2)) < 0.5
    rough = fly_scene(sc, ref, Wind(turbulence=3, turbulence_wind_mps=15.0), seed=1)
    assert rough.status is ExitStatus.COMPLETED, rough.message
    e2 = cross_track(ref, rough.pos)
    assert np.sqrt(np.mean(e2**2)) < 2.0
    assert np.sqrt(np.mean(e2**2)) > np.sqrt(np.mean(e**2))  # the turbulence was there
    assert np.abs(rough.wind).max() > 0.5


def test_turbulence_is_seeded(write_scene):
    sc = load_scene(write_scene(FLAT))
    ref = timed_reference(
        np.array([[20, 20, 220], [120, 20, 220]], float), SpeedLimits(cruise_mps=5.0)
    )
    w = Wind(turbulence=4, turbulence_wind_mps=15.0)
    a, b, c = (fly_scene(sc, ref, w, seed=s) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.pos, b.pos)
    assert not np.array_equal(a.pos, c.pos)
    assert a.seed == 3


def test_a_120_degree_corner_at_speed_shows_in_the_log(write_scene):
    sc = load_scene(write_scene(FLAT))
    corner = np.array(
        [[20, 20, 240], [170, 20, 240], [95, 150, 240]], float
    )  # 120° turn at the second point
    ref = constant_speed_reference(corner, 12.0)
    log = fly_scene(sc, ref, Wind(), seed=0)
    e = cross_track(ref, log.pos)
    assert e.max() > 3.0
    assert log.tilt_limit_frac > 0 or log.motor_saturation_frac > 0
    # the same corner through the speed profile slows down for the turn and is flown closely
    gentle = fly_scene(sc, timed_reference(corner), Wind(), seed=0)
    assert cross_track(gentle.reference, gentle.pos).max() < e.max()


def test_a_climb_steeper_than_the_thrust_allows_shows_in_the_log(write_scene):
    sc = load_scene(write_scene(FLAT))
    climb = np.array([[20, 20, 220], [25, 20, 420]], float)  # 200 m up at 15 m/s
    log = fly_scene(
        sc,
        constant_speed_reference(climb, 15.0),
        Wind(),
        seed=0,
        config=FlightConfig(timeout_s=20.0),
    )
    lag = np.linalg.norm(log.pos - log.pos_sp, axis=1)
    assert lag.max() > 20.0
    assert log.vel[:, 2].max() < 6.0  # the climb-rate limit holds, the reference runs away


PLATEAU = """
name = "plateau"
[terrain]
extent = [400.0, 200.0]
cell = 20.0
base = 4000.0
[mission]
start = [20.0, 100.0, 20.0]
goal = [380.0, 100.0, 80.0]
[weather]
temperature_c = 15.0
[vehicle]
model = "m300class"
payload_kg = 2.7
"""


def test_at_4000_m_a_loaded_m300class_climbs_with_its_reference_in_the_thin_air(write_scene):
    """In air of 2/3 the identification's density (4080 m, 15 °C: ISA + 26 K) the collective is
    the thrust demand through the thrust curve at T·ρ₀/ρ: the vehicle keeps the reference's
    height in a 45 % climb at 3.4 m/s, its thrust demand clear of the position loop's cap, and
    holds the hover on the throttle the controller expects there (without the compensation: the
    height 0.8 m behind, the demand pinned at m·19 m/s², the hover 0.1 of throttle off)."""
    sc = load_scene(write_scene(PLATEAU))
    vehicle = make_vehicle(sc)
    controller = default_controller(vehicle)
    climb = np.array([[20, 100, 4020], [150, 100, 4080], [380, 100, 4080]], float)
    log = fly(vehicle, controller, timed_reference(climb), sc, Wind(), seed=0)
    assert log.status is ExitStatus.COMPLETED, log.message
    lag = log.pos_sp[:, 2] - log.pos[:, 2]
    assert np.abs(lag).max() < 0.3, np.abs(lag).max()
    lim, mass = controller.limits, vehicle.load.mass_kg
    assert log.thrust_sp_n.max() < mass * (G + lim.accel_up_max_mps2), log.thrust_sp_n.max() / mass
    level = log.t > log.t[-1] - 3.0  # hovering at the goal
    air = vehicle.fdm["atmosphere/rho-slugs_ft3"] * 14.59390294 / 0.3048**3
    assert air / controller.plant.air_density_kg_m3 == pytest.approx(0.66, abs=0.01)
    sag = np.minimum(1.0, log.battery_v / vehicle.motor_volts)  # what the motors see of the ESCs
    hover = (log.esc[level] * sag[level, None]).mean()
    assert hover == pytest.approx(controller.hover_throttle, abs=0.01)
    assert controller.hover_throttle > controller.plant.hover_throttle + 0.1


def test_outcomes_building_terrain_timeout(write_scene):
    sc = load_scene(write_scene(FLAT))
    into_tower = np.array([[20, 20, 220], [200, 200, 220]], float)
    log = fly_scene(sc, timed_reference(into_tower), Wind(), seed=0)
    assert log.status is ExitStatus.CRASHED_OBSTACLE and "tower" in log.message
    assert log.status.terminated and log.status.crashed
    into_ground = np.array([[20, 20, 220], [120, 20, 195]], float)
    log = fly_scene(sc, constant_speed_reference(into_ground, 8.0), Wind(), seed=0)
    assert log.status is ExitStatus.CRASHED_TERRAIN and log.status.terminated
    assert log.status.crashed
    assert log.clearance[-1] <= Quadcopter.footprint.max_below_m  # the crash's own step is logged
    far = np.array([[20, 20, 220], [380, 20, 220]], float)
    log = fly_scene(sc, timed_reference(far), Wind(), seed=0, config=FlightConfig(timeout_s=5.0))
    assert log.status is ExitStatus.TIMED_OUT and log.status.truncated and not log.status.terminated
    assert not log.status.crashed


WALL = """
name = "wall"
[terrain]
extent = [200.0, 400.0]
cell = 10.0
base = 200.0
[mission]
start = [100.0, 20.0, 20.0]
goal = [100.0, 380.0, 20.0]
[[buildings]]
name = "the wall"
center = [100.0, 203.9]
size = [150.0, 1.0, 60.0]
"""


def test_a_thin_wall_is_hit_between_logged_steps(write_scene):
    # A 1 m wall across the path, flown at 15 m/s with the log at 5 Hz: 500 Hz / 5 Hz = every
    # 100th physics step is logged, and the vehicle moves 15 m/s × 0.2 s = 3 m from one logged
    # step to the next, three times the wall's thickness. A collision test on logged steps
    # alone steps over the wall (the logged samples of the flight without it straddle it: that
    # is checked below); tested on every physics step (0.03 m apart) it cannot be missed.
    walled = load_scene(write_scene(WALL, name="walled.toml"))
    (wall,) = walled.buildings
    line = np.array([[100.0, 20.0, 220.0], [100.0, 380.0, 220.0]])
    ref = timed_reference(line, SpeedLimits(cruise_mps=15.0, accel_mps2=3.0))
    config = FlightConfig(log_hz=5.0)
    assert wall.roof_m > 240.0 and wall.size_m[0] > 100.0  # wider and taller than the flight

    clear = fly_scene(
        load_scene(write_scene(WALL.split("[[buildings]]")[0], name="open.toml")),
        ref,
        Wind(),
        seed=0,
        config=config,
    )
    assert clear.status is ExitStatus.COMPLETED, clear.message
    box = box_table([wall])
    at_wall = np.abs(clear.pos[:, 1] - wall.center_m[1]) < 3.0
    assert np.linalg.norm(clear.vel[at_wall], axis=1).min() > 14.0  # at speed there
    assert all(first_box_hit(box, *p) == -1 for p in clear.pos.tolist())  # logged: stepped over

    log = fly_scene(walled, ref, Wind(), seed=0, config=config)
    assert log.status is ExitStatus.CRASHED_OBSTACLE, log.message
    assert log.status.crashed and "the wall" in log.message
    reach = Quadcopter.footprint.rotor_radius_m  # the crash's own step is logged: rotors in it
    assert first_box_hit(box, *log.pos[-1].tolist(), reach) == 0
    np.testing.assert_array_equal(log.pos[:-1], clear.pos[: len(log.pos) - 1])


def test_the_vehicle_and_the_controller_are_parts(write_scene):
    sc = load_scene(write_scene(FLAT))
    ref = timed_reference(np.array([[20, 20, 220], [60, 20, 225]], float))
    vehicle = make_vehicle(sc)
    controller = default_controller(vehicle)
    assert isinstance(vehicle, Vehicle) and isinstance(controller, FlightController)
    first = fly(vehicle, controller, ref, sc, Wind(turbulence=3, turbulence_wind_mps=10.0), seed=2)
    assert first.status is ExitStatus.COMPLETED, first.message
    # the same parts again: both are reset, the flight is the same
    again = fly(vehicle, controller, ref, sc, Wind(turbulence=3, turbulence_wind_mps=10.0), seed=2)
    np.testing.assert_array_equal(again.pos, first.pos)
    np.testing.assert_array_equal(again.esc, first.esc)

    class MotorsOff:
        """A controller of our own: it never spins the motors up."""

        dt = vehicle.dt
        hover_throttle = 0.0
        diagnostics = Diagnostics()

        def reset(self) -> None:
            self.steps = 0

        def step(self, state, ref):
            self.steps += 1
            return (0.0, 0.0, 0.0, 0.0)

    off = MotorsOff()
    assert isinstance(off, FlightController)
    log = fly(vehicle, off, ref, sc, Wind(), seed=0)
    assert log.status is ExitStatus.FELL, log.message  # it falls out of the sky
    assert off.steps == log.steps
    assert np.all(log.esc == 0.0) and log.pos[-1, 2] < log.pos[0, 2] - 5.0
    with pytest.raises(InputError, match="controller steps every"):
        fly(make_vehicle(sc, rate_hz=1000.0), controller, ref, sc)


class Recording(Controller):
    """The cascade, recording what each step saw: height, attitude, hold flag, integrators, and
    whether what it reads of the state it was given on that step is the vehicle's state at that
    moment: the body rates every step, the attitude on the attitude loop's steps, all of it on
    the position loop's (between those the flight loop gives it only what it reads)."""

    def __init__(self, vehicle: Quadcopter) -> None:
        self.vehicle = vehicle
        super().__init__(dt=vehicle.dt)

    def reset(self) -> None:
        super().reset()
        self.rows, self.current = [], []

    def step(self, s, ref):
        self.rows.append((s.z, s.roll, s.pitch, self.hold_integrators, *self.iv, *self.ir))
        now, k = self.vehicle.state(), self.k
        read = ["p", "q", "r"]
        if k % self.att_every == 0:
            read += ["roll", "pitch", "yaw"]
        if k % self.pos_every == 0:
            read += ["x", "y", "z", "vx", "vy", "vz"]
        self.current.append(all(getattr(s, f) == getattr(now, f) for f in read))
        return super().step(s, ref)


def test_a_ground_start_stands_still_with_its_integrators_held_until_lift_off(write_scene):
    sc = load_scene(write_scene(FLAT))
    ground = 200.0
    up_and_away = np.array([[20, 20, ground], [20, 20, ground + 5], [60, 20, ground + 8]], float)
    vehicle = make_vehicle(sc)
    rec = Recording(vehicle)
    log = fly(vehicle, rec, timed_reference(up_and_away), sc, Wind(), seed=0)
    assert log.status is ExitStatus.COMPLETED, log.message
    # the reference starts where the vehicle stands, its centre of gravity on the gear
    assert log.reference.pos[0, 2] == pytest.approx(ground + vehicle.gear_m)
    assert log.pos_sp[0, 2] == pytest.approx(log.pos[0, 2], abs=0.01)
    rows = np.array(rec.rows)
    held = rows[:, 3] > 0
    n_held = int(np.argmin(held))  # the steps on the gear, before lift-off
    assert n_held > 0 and not held[n_held:].any()  # held from the start, then released for good
    assert rows[n_held, 0] - ground > vehicle.gear_m + LIFT_OFF_M  # released once lifted off
    assert np.all(rows[:n_held, 4:] == 0.0)  # every integrator zero until lift-off
    assert np.degrees(np.abs(rows[:n_held, 1:3]).max()) < 1.0  # level on the gear
    assert np.abs(rows[n_held:, 4:]).max() > 0.0  # and integrating once airborne


def test_the_controller_acts_on_the_state_after_the_last_physics_step(write_scene):
    sc = load_scene(write_scene(FLAT))
    vehicle = make_vehicle(sc)
    rec = Recording(vehicle)
    ref = timed_reference(np.array([[20, 20, 220], [40, 25, 222]], float))
    log = fly(vehicle, rec, ref, sc, Wind(turbulence=3, turbulence_wind_mps=10.0), seed=1)
    assert log.status is ExitStatus.COMPLETED, log.message
    assert len(rec.current) == log.steps and all(rec.current)  # no step of delay


def _state(z=100.0, roll=0.0, pitch=0.0, v=(0.0, 0.0, 0.0)):
    return State(0.0, 0.0, z, *v, roll, pitch, 0.0, 0.0, 0.0, 0.0)


def test_each_exit_test_on_its_own():
    assert exits.diverged(1.0, _state()) is None
    assert exits.diverged(1.0, _state(z=math.nan))[0] is ExitStatus.DIVERGED
    assert exits.took_off(0.6) and not exits.took_off(0.4)
    # loss of control: 20° of roll, 40° from its setpoint, still, for 2 s without a break
    lost = exits.LossOfControl()
    tilted, level, d = _state(roll=math.radians(20)), _state(), Diagnostics(roll_sp=-0.35)
    assert lost(0.0, tilted, d) is None and lost(1.0, tilted, d) is None
    assert lost(1.5, level, d) is None  # a break restarts the clock
    assert lost(2.0, tilted, d) is None and lost(3.9, tilted, d) is None
    status, message = lost(4.0, tilted, d)
    assert status is ExitStatus.LOST_CONTROL and "for 2 s" in message
    assert status.terminated and not status.crashed  # a loss of control is not a crash
    assert lost(5.0, tilted, Diagnostics(roll_sp=0.2)) is None  # tracking its setpoint
    # the goal: after the reference's end, within tolerance, slow or settled long enough
    cfg, goal = FlightConfig(goal_tolerance_m=2.0, settle_s=3.0), (0.0, 0.0, 101.0)
    assert exits.goal_reached(9.0, _state(), goal, 10.0, cfg) is None
    assert exits.goal_reached(10.0, _state(), goal, 10.0, cfg)[0] is ExitStatus.COMPLETED
    assert exits.goal_reached(10.0, _state(v=(1.0, 0.0, 0.0)), goal, 10.0, cfg) is None
    assert exits.goal_reached(13.0, _state(v=(1.0, 0.0, 0.0)), goal, 10.0, cfg) is not None
    assert exits.goal_reached(20.0, _state(z=97.0), goal, 10.0, cfg) is None
    assert exits.timeout_s(20.0, FlightConfig()) == 60.0
    assert exits.timeout_s(20.0, FlightConfig(timeout_s=5.0)) == 5.0
    assert [s for s in ExitStatus if s.crashed] == [
        ExitStatus.CRASHED_TERRAIN,
        ExitStatus.CRASHED_OBSTACLE,
    ]


def test_a_gust_blows(write_scene):
    sc = load_scene(write_scene(FLAT))
    from psoba.scene import Gust

    ref = timed_reference(
        np.array([[20, 20, 220], [60, 20, 220]], float), SpeedLimits(cruise_mps=3.0)
    )
    log = fly_scene(sc, ref, Wind(gusts=(Gust(2.0, 1.0, 2.0, 6.0, (0.0, 1.0, 0.0)),)), seed=0)
    north = log.wind[:, 1]
    assert north.max() == pytest.approx(6.0, abs=0.3)
    assert abs(north[log.t < 1.5]).max() < 1e-9


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: timed_reference(np.array([[0, 0, 0], [np.nan, 0, 0]])), "NaN"),
        (lambda: timed_reference(np.array([[0, 0, 0.0]])), "at least two points"),
        (lambda: SpeedLimits(cruise_mps=0.0), "positive"),
        (lambda: SpeedLimits(accel_mps2=-1.0), "positive"),
        (lambda: Wind(turbulence=8), "0–7"),
        (lambda: Quadcopter(TangentPlane(0, 0), rate_hz=100.0), "500 Hz"),
        (lambda: FlightConfig(log_hz=0.5), "from 1 Hz"),
        (lambda: FlightConfig(goal_tolerance_m=True), "positive"),
        (lambda: Controller(air_temperature_c=True), "must be a number"),
        (lambda: Controller(air_temperature_c=math.nan), "must be a number"),
    ],
)
def test_bad_input_is_a_value_error(make, match):
    with pytest.raises(InputError, match=match):
        make()


def test_a_start_below_the_terrain_is_refused(write_scene):
    sc = load_scene(write_scene(FLAT))
    ref = timed_reference(np.array([[20, 20, 150], [60, 20, 220]], float))
    with pytest.raises(InputError, match="below the terrain"):
        fly_scene(sc, ref, Wind(), seed=0)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_a_bad_seed_is_refused(write_scene, seed):
    sc = load_scene(write_scene(FLAT))
    ref = timed_reference(np.array([[20, 20, 220], [60, 20, 220]], float))
    with pytest.raises(InputError, match="seed"):
        fly_scene(sc, ref, Wind(), seed=seed)
