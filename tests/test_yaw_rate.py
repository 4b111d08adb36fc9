"""The yaw rate is judged against the vehicle's yaw limit, the roll and pitch rates against its
angular-velocity limit: a multicopter turns about its thrust axis far slower than it rolls
(the M300 class: 100 °/s against 300 °/s), so one limit for all three axes would pass a yaw the
vehicle cannot fly."""

from dataclasses import replace

import numpy as np

from flightsim.sim import FlightConfig, fly_scene
from flightsim.trajectory import timed_reference
from flightsim.vehicles import VEHICLES
from psoba.scene import Wind, load_scene
from validation.checks import FlyLimits
from validation.flown import flight_checks

FLAT = """
name = "flat"
[terrain]
extent = [300.0, 300.0]
cell = 10.0
base = 100.0
[mission]
start = [20.0, 20.0, 30.0]
goal = [20.0, 250.0, 30.0]
"""


def _corner_flight(write_scene):
    """Two legs at a right angle, 30 m up over flat ground, on the true state in calm air."""
    scene = load_scene(write_scene(FLAT))
    line = np.array([[20.0, 20.0, 130.0], [250.0, 20.0, 130.0], [250.0, 250.0, 130.0]])
    log = fly_scene(scene, timed_reference(line), Wind(), seed=0, config=FlightConfig(log_hz=50.0))
    return scene, log


def test_the_yaw_rate_has_its_own_check_and_the_body_rates_leave_yaw_out(write_scene):
    scene, log = _corner_flight(write_scene)
    checks = {c.id: c for c in flight_checks(scene, log, FlyLimits(), Wind())}
    deg = np.degrees(np.abs(log.rates))
    yaw, body = checks["yaw_rate"], checks["body_rates"]
    # the corner turns the heading 90°: the flight yaws, and its check reads |r| exactly
    assert yaw.value == deg[:, 2].max() > 20.0, yaw
    assert body.value == deg[:, :2].max(), body
    assert yaw.limit == FlyLimits().max_yaw_rate_deg_s and yaw.passed
    # a yaw limit below the rate flown fails the yaw check alone
    tight = FlyLimits(max_yaw_rate_deg_s=0.5 * yaw.value)
    again = {c.id: c for c in flight_checks(scene, log, tight, Wind())}
    assert not again["yaw_rate"].passed and again["body_rates"].passed
    # a spin about z alone (roll and pitch rates at rest) moves only the yaw check
    spin = np.zeros_like(log.rates)
    spin[:, 2] = np.radians(150.0)
    spun = {c.id: c for c in flight_checks(scene, replace(log, rates=spin), FlyLimits(), Wind())}
    assert spun["body_rates"].value == 0.0 and spun["body_rates"].passed
    assert np.isclose(spun["yaw_rate"].value, 150.0) and not spun["yaw_rate"].passed


def test_the_limits_are_the_vehicles():
    for spec in VEHICLES.values():
        lim = FlyLimits.for_vehicle(spec)
        assert lim.max_yaw_rate_deg_s == spec.max_yaw_rate_deg_s
        assert lim.max_rate_deg_s == spec.max_rate_deg_s
    assert FlyLimits.for_vehicle(VEHICLES["m300class"]).max_yaw_rate_deg_s == 100.0


def test_the_tilt_held_at_its_limit_passes_and_one_over_it_fails(write_scene):
    """The attitude loop follows a setpoint held at the tilt limit to thousandths of a degree
    over it; the check allows TILT_TOL_DEG for that, not more."""
    from validation.flown import TILT_TOL_DEG

    scene, log = _corner_flight(write_scene)
    top = float(np.degrees(log.tilt).max())
    for over, ok in ((0.003, True), (TILT_TOL_DEG + 0.01, False)):
        lim = FlyLimits(max_tilt_deg=top - over)
        c = {c.id: c for c in flight_checks(scene, log, lim, Wind())}["flown_tilt"]
        assert c.passed is ok and c.value == top, (over, c)


def test_a_failed_value_prints_apart_from_its_limit():
    from validation.cli_text import _value

    assert _value(30.0000142, 30.0, False).strip() == "30.00001"
    assert _value(30.0000142, 30.0, True).strip() == "30.000"
    assert _value(0.000113, 0.0, False).strip() == "0.0001"
    assert _value(12.5, 10.0, False).strip() == "12.500"
