"""The vehicle's service ceiling: the highest altitude above sea level its maker lets it fly
(the M300 class: 5000 m on its standard propellers), judged on the plan and the flight, and a
mission whose ends lie above it refused before anything is planned."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flightsim.sim import FlightConfig, fly_scene
from flightsim.trajectory import timed_reference
from flightsim.vehicles import VEHICLES
from psoba.errors import InputError
from psoba.planner import PlanParams, plan
from psoba.scene import Wind, load_scene
from validation.checks import FlyLimits, plan_checks
from validation.cli import main
from validation.flown import flight_checks
from validation.preflight import require_ceiling

HIGH = """
name = "high"
[terrain]
extent = [400.0, 300.0]
cell = 10.0
base = BASE
[mission]
start = [20.0, 150.0, 0.0]
goal = [380.0, 150.0, 0.0]
[airspace]
min_clearance = 20.0
ceiling_agl = 80.0
[vehicle]
model = "m300class"
[sensors]
profile = "ideal"
"""


def test_the_ceiling_is_the_makers_and_none_without_a_published_one():
    m300, f450 = VEHICLES["m300class"], VEHICLES["f450"]
    assert m300.service_ceiling_m == 5000.0 and m300.limits_dict()["service_ceiling_m"] == 5000.0
    assert FlyLimits.for_vehicle(m300).max_altitude_amsl_m == 5000.0
    assert math.isinf(f450.service_ceiling_m) and "service_ceiling_m" not in f450.limits_dict()
    assert FlyLimits.for_vehicle(f450).max_altitude_amsl_m is None
    assert FlyLimits().max_altitude_amsl_m is None
    for bad in (0.0, -5.0, math.nan):
        with pytest.raises(InputError, match="service_ceiling_m"):
            replace(m300, service_ceiling_m=bad)
    with pytest.raises(InputError, match="max_altitude_amsl_m"):
        FlyLimits(max_altitude_amsl_m=20000.0)


def test_the_plan_and_the_flight_are_judged_against_it(write_scene):
    scene = load_scene(write_scene(HIGH.replace("BASE", "100.0")))
    p = plan(scene, "psoba", PlanParams(pop=10, iterations=5), rng=0)
    top = float(p.curve[:, 2].max())
    assert top > 120.0  # at least the 20 m clearance over the 100 m ground
    below, above = (
        FlyLimits(max_altitude_amsl_m=top + 1.0),
        FlyLimits(max_altitude_amsl_m=top - 1.0),
    )
    by = {c.id: c for c in plan_checks(scene, p, below)}
    c = by["planned_service_ceiling"]
    assert c.passed and c.value == top and c.limit == top + 1.0 and c.unit == "m AMSL"
    c = {c.id: c for c in plan_checks(scene, p, above)}["planned_service_ceiling"]
    assert not c.passed and c.where[2] == top
    # without a ceiling (the F450: none published) there is no such check
    assert "planned_service_ceiling" not in {c.id for c in plan_checks(scene, p, FlyLimits())}

    line = np.array([[20.0, 150.0, 130.0], [380.0, 150.0, 130.0]])
    log = fly_scene(scene, timed_reference(line), Wind(), seed=0, config=FlightConfig(log_hz=50.0))
    flown = float(log.pos[:, 2].max())
    for lim, ok in ((flown + 0.5, True), (flown - 0.5, False)):
        checks = {c.id: c for c in flight_checks(scene, log, FlyLimits(max_altitude_amsl_m=lim))}
        c = checks["flown_service_ceiling"]
        assert c.passed is ok and c.value == flown and c.when is not None, c
    assert "flown_service_ceiling" not in {c.id for c in flight_checks(scene, log, FlyLimits())}


def test_a_mission_ending_above_the_ceiling_is_refused_with_one_line(write_scene, tmp_path, capsys):
    path = write_scene(HIGH.replace("BASE", "4990.0"))  # ground 4990 m: the goal's climb above
    scene = load_scene(path)
    with pytest.raises(
        InputError,
        match=r"above the service ceiling max_altitude_amsl_m = 5000 m \(the m300class's",
    ) as err:
        require_ceiling(scene, FlyLimits.for_vehicle(VEHICLES["m300class"]), "m300class")
    # the start itself is at 4990 m: what passes the ceiling is its take-off point 20 m up
    assert "start's take-off point (the minimum clearance above it) reaches 5010.00 m" in str(
        err.value
    )
    assert "the minimum clearance a lower height" in str(err.value)
    # an end within the goal tolerance under it: the flight holding there would break it
    near = load_scene(write_scene(HIGH.replace("BASE", "4978.5"), name="near.toml"))  # 4998.5 m
    with pytest.raises(InputError, match="less than the 2 m goal tolerance under the service"):
        require_ceiling(near, FlyLimits.for_vehicle(VEHICLES["m300class"]), "m300class")
    ok = load_scene(write_scene(HIGH.replace("BASE", "4977.5"), name="ok.toml"))  # 4997.5 m
    require_ceiling(ok, FlyLimits.for_vehicle(VEHICLES["m300class"]), "m300class")
    require_ceiling(scene, FlyLimits.for_vehicle(VEHICLES["f450"]), "f450")  # none: flown
    out = tmp_path / "o"
    assert main(["--scene", str(path), "--out", str(out), "--no-recording"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "service ceiling" in err and "Traceback" not in err
    assert not out.exists()
    # a plan-only campaign too: a plan to an end above it is no plan for that vehicle
    camp = ["campaign", "--scene", str(path), "--runs", "1", "--no-fly", "--out", str(out)]
    assert main(camp) == 2 and "service ceiling" in capsys.readouterr().err and not out.exists()
    assert main(["--scene", str(path), "--out", str(out), "--vehicle", "f450",
                 "--pop", "10", "--iterations", "5", "--replan", "0", "--no-recording"]) in (0, 1)  # fmt: skip
    assert (out / "report.json").exists()


def test_the_summary_names_the_vehicle_flown_and_its_ceiling(write_scene, capsys):
    path = write_scene(HIGH.replace("BASE", "100.0"))
    assert main(["--scene", str(path), "--describe"]) == 0
    line = [r for r in capsys.readouterr().out.splitlines() if r.startswith("vehicle ")]
    assert len(line) == 1 and line[0].split()[1] == "m300class,", line
    assert "flown at 6.3 kg with 0 kg of payload" in line[0]
    assert line[0].endswith("service ceiling 5000 m above sea level")
    assert main(["--scene", str(path), "--describe", "--vehicle", "f450"]) == 0
    out = capsys.readouterr().out
    assert "vehicle    f450, " in out and "service ceiling none published" in out


def test_a_plan_only_campaign_judges_the_plan_against_the_vehicles_ceiling(write_scene):
    from validation.campaign.run import _planned

    ridge = HIGH.replace("BASE", "4950.0").replace(
        "[mission]",
        "[[terrain.peaks]]\ncenter = [200.0, 150.0]\nheight = 40.0\nspread = [40.0, 300.0]\n"
        "[mission]",
    )  # the ends at 4950 m, a ridge to 4990 m between them: 20 m over it is above 5000 m
    scene = load_scene(write_scene(ridge))
    p = plan(scene, "psoba", PlanParams(pop=10, iterations=5), rng=0)
    assert p.curve[:, 2].max() > 5000.0
    failed = _planned(scene, p)["failed_checks"]
    assert "planned altitude under service ceiling" in failed.split(";"), failed


RIDGE = HIGH.replace("BASE", "4900.0").replace(
    "[mission]",
    "[[terrain.peaks]]\ncenter = [200.0, 150.0]\nheight = 60.0\nspread = [40.0, 300.0]\n[mission]",
)  # a ridge to 4960 m across the route: 30 m over it leaves 10 m under 5000 m


def test_the_planner_keeps_under_the_vehicles_ceiling(write_scene):
    from validation.pipeline import run
    from validation.replan import planned_with

    scene = load_scene(write_scene(RIDGE.replace("min_clearance = 20.0", "min_clearance = 30.0")))
    lim = FlyLimits.for_vehicle(VEHICLES["m300class"])
    planned, _ = planned_with(scene, PlanParams(), lim)
    assert planned.airspace.ceiling_amsl_m == 5000.0 and math.isinf(scene.airspace.ceiling_amsl_m)
    o = run(scene, "psoba", 1, PlanParams(pop=20, iterations=10))
    by = {c.id: c for c in o.checks}
    assert o.plan.feasible and by["planned_terrain_clearance"].passed
    assert by["planned_service_ceiling"].passed and o.plan.curve[:, 2].max() <= 5000.0


def test_a_flight_over_the_ceiling_lowers_the_planners(write_scene):
    from types import SimpleNamespace

    from validation.replan_changes import Failure, Setup, change

    scene = load_scene(write_scene(RIDGE.replace("min_clearance = 20.0", "min_clearance = 30.0")))
    scene = replace(scene, airspace=replace(scene.airspace, ceiling_amsl_m=5000.0))
    p = plan(scene, "psoba", PlanParams(pop=10, iterations=5), rng=1)
    o = SimpleNamespace(
        plan=p, scene=scene, wind=SimpleNamespace(steady_mps=(0, 0, 0)), limits=FlyLimits()
    )
    over = Failure(
        "flown_service_ceiling", "nominal", 5000.4, 5000.0, 30.0, (200.0, 150.0, 5000.4), 180.0
    )
    new, ch, limit = change(Setup(scene, p.params, 5.0), [over], [], o)
    assert limit is None and [c["kind"] for c in ch] == ["service_ceiling"]
    assert new.scene.airspace.ceiling_amsl_m == pytest.approx(5000.0 - (2 * 0.4 + 0.5))
    # lowered to within 1 m of the take-off point: no path can meet it
    low = replace(
        scene, airspace=replace(scene.airspace, ceiling_amsl_m=scene.mission.takeoff_m[2] + 1.5)
    )
    _, _, limit = change(Setup(low, p.params, 5.0), [over], [], o)
    assert (
        limit is not None
        and limit.startswith("service ceiling:")
        and "no room for any path" in limit
    )


def test_the_summary_names_a_gates_files_limits(write_scene, tmp_path, capsys):
    path = write_scene(HIGH.replace("BASE", "100.0"))
    gates = tmp_path / "g.toml"
    gates.write_text("[limits]\nmax_altitude_amsl_m = 900.0\nmax_tilt_deg = 20.0\n")
    out = tmp_path / "o"
    args = ["--scene", str(path), "--gates", str(gates), "--out", str(out), "--pop", "10",
            "--iterations", "5", "--replan", "0", "--no-recording"]  # fmt: skip
    assert main(args) in (0, 1)
    line = [r for r in capsys.readouterr().out.splitlines() if r.startswith("limits ")]
    assert line == [
        "limits     from the gates file, checked instead of the scene's and the vehicle's: "
        "max_tilt_deg = 20, max_altitude_amsl_m = 900"
    ], line


def test_a_peak_above_the_ceiling_off_the_route_leaves_the_plan_under_it(write_scene):
    """No ceiling above ground, and a peak beyond the service ceiling beside the route: the
    encoding's top is the service ceiling, the drawn paths start over the ground under it."""
    from validation.pipeline import run

    text = """
name = "peak"
[terrain]
extent = [600.0, 400.0]
cell = 10.0
base = 4950.0
[[terrain.peaks]]
center = [300.0, 360.0]
height = 200.0
spread = [40.0, 40.0]
[mission]
start = [30.0, 100.0, 0.0]
goal = [570.0, 100.0, 0.0]
[airspace]
min_clearance = 20.0
[vehicle]
model = "m300class"
[sensors]
profile = "ideal"
"""
    scene = load_scene(write_scene(text))
    assert scene.terrain.elevation_range_m[1] > 5000.0 and math.isinf(scene.airspace.ceiling_agl_m)
    o = run(scene, "psoba", 1, PlanParams(pop=20, iterations=10))
    assert o.plan.feasible and o.verdict == "flyable"
    assert o.plan.curve[:, 2].max() <= 5000.0


def test_the_repair_and_the_plans_measure_know_the_service_ceiling(write_scene):
    """A curve over the service ceiling breaks it in the plan's own measure (what the repair
    and the feasibility rules compare), named, and the repair's constraints pull it back."""
    from psoba.constraints import Limits, measure
    from psoba.cost import CostParams
    from psoba.manoeuvre import curve_manoeuvres, plane_spacing_m

    scene = load_scene(write_scene(RIDGE.replace("min_clearance = 20.0", "min_clearance = 30.0")))
    scene = replace(scene, airspace=replace(scene.airspace, ceiling_amsl_m=4980.0))
    p = plan(replace(scene, airspace=replace(scene.airspace, ceiling_amsl_m=math.inf)), "psoba",
             PlanParams(pop=10, iterations=5), rng=1)  # fmt: skip
    assert p.curve[:, 2].max() > 4980.0  # made without the ceiling
    spacing = plane_spacing_m(scene, p.params.n_nodes)
    lim = Limits.of(scene, CostParams(), 1.0, spacing)
    assert lim.ceiling_amsl == 4980.0
    man = curve_manoeuvres(p.nodes, p.params.degree, spacing)
    m = measure(scene, p.curve, man, lim)
    (b,) = [b for b in m.breaches if b.constraint == "service_ceiling"]
    assert b.limit == 4980.0 and b.worst == pytest.approx(p.curve[:, 2].max())
    assert "altitude under the service ceiling" in str(b) and m.terms["service_ceiling"] > 0


def test_a_gates_clearance_that_lifts_an_end_over_the_ceiling_is_refused(write_scene):
    """The plan's take-off and landing points rise to a gates file's larger clearance: above
    the service ceiling, no flight to or from them stays under it."""
    scene = load_scene(write_scene(HIGH.replace("BASE", "4960.0")))  # the points 20 m up: 4980 m
    m300 = FlyLimits.for_vehicle(VEHICLES["m300class"])
    require_ceiling(scene, m300, "m300class")  # 4980 m: flown
    with pytest.raises(
        InputError,
        match=r"start.s take-off point \(the minimum clearance above it\) reaches 5005\.00 m",
    ):
        require_ceiling(scene, replace(m300, min_clearance_m=45.0), "m300class")


def test_a_plan_held_at_the_ceiling_under_a_ridge_names_the_ceiling(write_scene):
    from validation.pipeline import run

    scene = load_scene(write_scene(RIDGE.replace("min_clearance = 20.0", "min_clearance = 30.0")))
    lim = FlyLimits.for_vehicle(
        VEHICLES["m300class"], max_altitude_amsl_m=4975.0
    )  # ridge + 30 = 4990
    o = run(scene, "psoba", 1, PlanParams(pop=10, iterations=5), limits=lim)
    assert not o.plan.feasible
    assert "held at the vehicle's service ceiling of 4975 m above sea level" in o.plan.message
