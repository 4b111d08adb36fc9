"""What the report says of the thrust that ran out and of the terrain clearance near the pads:
``flight.thrust_limit_frac`` and the early end's cause, and the flown terrain clearance's value
(the footprint's height) and limit (the requirement where it was least)."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import CLI_SCENE

from flightsim.parts import make_vehicle, scene_loadout
from psoba.planner import PlanParams
from psoba.scene import load_scene
from validation.checks import FlyLimits
from validation.flown import (
    density_altitude_m,
    flown_required_clearance,
    goal_allowance,
    goal_allowance_down,
    thrust_phrase,
)
from validation.pipeline import judge, run

# a flat scene, the start on the ground, the goal 10 m above it
FLAT = CLI_SCENE.replace('name = "base"', 'name = "{name}"').replace("base = 0.0", "base = {base}")
# the same on a plateau 8800 m high at 50 °C, with the heavy vehicle at its full payload: the
# collective at its thrust cap cannot lift it more than a few metres
PLATEAU = (
    FLAT.format(name="plateau", base=8800.0)
    + """
[vehicle]
model = "m300class"
payload_kg = 2.7
[weather]
temperature_c = 50.0
"""
)
FEW = PlanParams(pop=10, iterations=5)


def _scene(tmp_path, text: str):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return load_scene(path)


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    scene = _scene(tmp_path_factory.mktemp("flat"), FLAT.format(name="flat", base=0.0))
    return scene, run(scene, "psoba", 1, FEW)


def _by_id(outcome) -> dict:
    return {c.id: c for c in outcome.checks}


def test_a_vehicle_without_the_thrust_to_climb_is_said_to_be_at_its_thrust_limit(tmp_path):
    scene = _scene(tmp_path, PLATEAU)
    # above the maker's 5000 m service ceiling, which a gates file's [limits] lifts here (as for
    # high-altitude propellers): what the physics then gives is the point
    lim = FlyLimits.for_vehicle(scene_loadout(scene).spec, max_altitude_amsl_m=10000.0)
    o = run(scene, "psoba", 1, FEW, limits=lim)
    flight = o.report["flight"]
    assert flight["terminated"] and not flight["reached_goal"]
    assert flight["thrust_limit_frac"] > 0.8, flight["thrust_limit_frac"]
    cause = flight["cause"]
    assert cause.startswith("landed away from the goal in calm air, its thrust at its limit")
    assert "kg/m³: density altitude" in cause, cause
    # no new pass/fail check: the motors themselves never saturate
    assert _by_id(o)["motor_saturation"].passed
    # the density altitude of the air met: above the plateau, the air hotter than the ISA's
    words = cause.split("density altitude ")[1]
    assert 8800.0 < float(words.split(" m")[0]) < 11000.0
    # the pack beside the air (the cap falls with its voltage), not nearly empty here
    assert "; the pack at " in cause and "of its take-off voltage)" in cause
    assert "nearly empty" not in cause
    # the same run-up with the pack at 4 %: the pack is named first
    log = o.log
    empty = replace(log, battery_soc=np.full_like(log.battery_soc, 0.04))
    words = thrust_phrase(scene, empty, np.ones(len(log.t), bool), 0)
    assert words.startswith(", its thrust at its limit with its pack nearly empty (the collective")
    assert "; the pack at 4% and " in words


def test_an_ordinary_flight_is_rarely_at_its_thrust_limit(flat):
    _, o = flat
    flight = o.report["flight"]
    assert flight["reached_goal"] and flight["cause"] is None
    assert 0.0 <= flight["thrust_limit_frac"] < 0.05, flight["thrust_limit_frac"]


def test_density_altitude_inverts_the_standard_atmosphere():
    from flightsim.atmosphere import density_kg_m3

    for z in (0.0, 1500.0, 8800.0):
        assert density_altitude_m(density_kg_m3(z)) == pytest.approx(z, abs=1e-6)
    assert density_altitude_m(density_kg_m3(4000.0, 30.0)) > 4000.0  # hot air: thinner


def test_the_terrain_clearance_near_a_ground_start_is_a_height_against_the_local_requirement(flat):
    scene, o = flat
    c = _by_id(o)["flown_terrain_clearance"]
    fp = make_vehicle(scene, load=scene_loadout(scene)).footprint
    frac = 3.0 * o.limits.flown_clearance_frac
    where = np.array([c.where])
    # the least margin away from the pads: the value is the footprint's height there, at most
    # the centre's less the gear (flat ground at 0 m; tilted, a rotor tip is lower)
    assert c.limit == frac and c.passed
    assert (
        where[0, 2] - fp.gear_drop_m - fp.rotor_radius_m < c.value <= where[0, 2] - fp.gear_drop_m
    )
    allowed, _ = goal_allowance(o.log, o.limits.goal_tolerance_m)
    down = goal_allowance_down(o.log, o.limits.goal_tolerance_m)
    need = flown_required_clearance(scene, where, frac, fp, allowed, down)[0]
    assert c.limit == pytest.approx(need, abs=1e-9)
    assert c.extra["margin_m"] == pytest.approx(c.value - c.limit, abs=1e-12)
    assert c.extra["limit_away_m"] == frac


def test_a_clearance_above_what_is_flown_fails_with_a_height(flat):
    scene, o = flat
    lim = replace(FlyLimits.for_vehicle(scene_loadout(scene).spec), min_clearance_m=1000.0)
    big = judge(scene, o.plan, 1, limits=lim)
    c = _by_id(big)["flown_terrain_clearance"]
    assert not c.passed and c.value < c.limit
    # a height above the flat ground, within the 60 m ceiling: the footprint's, under the centre
    assert 0.0 < c.value < c.where[2] <= 60.0
    assert c.extra["margin_m"] == pytest.approx(c.value - c.limit, abs=1e-12)
    assert c.extra["margin_m"] < 0.0
    assert c.limit <= 500.0 == c.extra["limit_away_m"]


def test_the_dispersions_margin_of_the_terrain_clearance_is_of_its_limit_away_from_the_pads():
    """(value − limit) as a share of the full requirement, as when the value was the shifted
    margin: a requirement near 0 by a pad does not make the margin huge."""
    from validation.checks import check
    from validation.dispersions_stats import check_margins

    near = check(
        "flown_terrain_clearance", True, 0.37, 0.0, "m", "min", extra={"limit_away_m": 1.5}
    )
    away = check(
        "flown_terrain_clearance", False, 1.2, 1.5, "m", "min", extra={"limit_away_m": 1.5}
    )
    assert check_margins([near])["flown_terrain_clearance"] == pytest.approx(0.37 / 1.5)
    assert check_margins([away])["flown_terrain_clearance"] == pytest.approx(-0.3 / 1.5)


def test_a_ground_start_is_not_the_flights_least_clearance(flat):
    """Climbing off its pad, the vehicle's first sample in the air has the least margin there
    is (the gear's height over a requirement of 0): the check reports the least margin where
    the full clearance is due instead, unless the vehicle was too low somewhere."""
    from validation.flown import flight_checks

    scene, o = flat
    frac = scene.airspace.min_clearance_m * o.limits.flown_clearance_frac
    c = _by_id(o)["flown_terrain_clearance"]
    assert c.passed and c.limit == frac and "near a pad" not in c.detail, c
    assert c.value > 1.5 * frac  # cruising at the planned clearance, not 0.4 m over the pad
    # lowered below the requirement mid-flight, it fails there
    log = o.log
    k = len(log.t) // 2
    pos = log.pos.copy()
    pos[k, 2] = log.terrain_m[k] + 0.5 * frac
    low = {c.id: c for c in flight_checks(scene, replace(log, pos=pos), o.limits)}
    bad = low["flown_terrain_clearance"]
    assert not bad.passed and bad.when == pytest.approx(float(log.t[k])), bad
