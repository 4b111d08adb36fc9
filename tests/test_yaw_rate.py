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
    """The attitude loop follows a setpoint held at the tilt limit a little over it in a gust:
    over the limit only while the controller holds its tilt limit, and by at most TILT_HELD_DEG,
    is the limit held; anywhere else, or further, the limit broken."""
    from validation.flown import TILT_HELD_DEG

    scene, log = _corner_flight(write_scene)
    top = float(np.degrees(log.tilt).max())
    held = replace(log, tilt_limited=np.ones(len(log.t), bool))  # held on every sample

    def tilt_check(lg, limit):
        return {c.id: c for c in flight_checks(scene, lg, FlyLimits(max_tilt_deg=limit), Wind())}[
            "flown_tilt"
        ]

    assert not tilt_check(log, top - 0.003).passed  # not held: 0.003° over is over
    c = tilt_check(held, top - 0.05)
    assert c.passed and c.value == top and "held its tilt limit" in c.detail, c
    assert not tilt_check(held, top - TILT_HELD_DEG - 0.01).passed  # held, but too far over
    assert tilt_check(log, top).passed and tilt_check(log, top).detail == ""


def test_a_failed_value_prints_apart_from_its_limit():
    from validation.cli_text import _value

    assert _value(30.0000142, 30.0, False).strip() == "30.00001"
    assert _value(30.0000142, 30.0, True).strip() == "30.000"
    assert _value(0.000113, 0.0, False).strip() == "0.0001"
    assert _value(12.5, 10.0, False).strip() == "12.500"


def test_a_failed_row_prints_its_limit_to_the_values_decimals():
    from validation.checks import check
    from validation.cli_text import check_table

    row = check_table([check("goal_reached", False, 7.29262, 7.29301, "m", "max")])
    assert "7.2926 ≤ 7.2930" in row, row  # not "7.2926 ≤ 7.293", which reads as below it
    assert "20.000 ≤ 30 " in check_table([check("flown_tilt", True, 20.0, 30.0, "deg", "max")])


def test_the_tilt_held_covers_the_attitudes_lag_after_the_limit_is_released(write_scene):
    """The attitude follows a setpoint released from the tilt limit some 40–60 ms late: samples
    over the limit within 0.1 s after the controller held it are the limit held too."""
    from validation.cli_text import check_table
    from validation.flown import _held

    t = np.arange(10) * 0.02
    held = _held(t, np.array([0, 0, 1, 1, 0, 0, 0, 0, 0, 0], bool))
    assert list(held) == [False, False] + [True] * 7 + [False]  # 0.04–0.16 s: up to 0.1 s after
    scene, log = _corner_flight(write_scene)
    top = float(np.degrees(log.tilt).max())
    k = int(np.argmax(log.tilt))
    lim = FlyLimits(max_tilt_deg=top - 0.05)

    def tilt(released: int):  # the limit released for 2·released + 1 samples about the peak
        limited = np.ones(len(log.t), bool)
        limited[k - released : k + released + 1] = False
        lg = replace(log, tilt_limited=limited)
        return {c.id: c for c in flight_checks(scene, lg, lim, Wind())}["flown_tilt"]

    c = tilt(1)  # 20 ms before the peak to 20 ms after it, at 50 Hz: within the lag
    assert c.passed and "held its tilt limit" in check_table([c]), c  # and the table says why
    assert not tilt(10).passed  # 0.2 s and more after the limit was released: broken
