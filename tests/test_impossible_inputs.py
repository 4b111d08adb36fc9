"""Scenes no path can fly and inputs no flight can keep: refused up front, or failed fast with the
reason; replans that would repeat a path stop."""

import inspect
import math
from types import SimpleNamespace

import numpy as np
import pytest

from psoba.constraints import Limits
from psoba.encoding import Encoding
from psoba.errors import InputError
from psoba.manoeuvre import plane_spacing_m
from psoba.planner import PlanParams, plan
from psoba.scene import load_scene
from validation import cli

# a no-fly zone across the whole map between take-off and landing: no path on it gets through
WALL = """
name = "wall"
[terrain]
extent = [400.0, 200.0]
cell = 4.0
[mission]
start = [10.0, 100.0, 0.0]
goal = [390.0, 100.0, 10.0]
cruise_speed = 8.0
[airspace]
ceiling_agl = 60.0
min_clearance = 5.0
[[no_fly]]
center = [200.0, 100.0]
radius = 150.0
"""
SMALL = PlanParams(pop=10, iterations=3, n_nodes=10, constraints="hard")
OPEN = WALL[: WALL.index("[[no_fly]]")]  # the same scene without the zone


def test_a_wall_across_every_path_is_said_before_any_repair(write_scene):
    sc = load_scene(str(write_scene(WALL)))
    p = plan(sc, "psoba", SMALL, rng=1)
    assert not p.feasible and not p.repaired and p.repair_nfev == 0
    assert "no path can keep the limits: every point of the plane" in p.repair_message
    assert "from 100 m right to 100 m left of the line and from 5 to 60 m" in p.repair_message
    assert "within 1 m of the no-fly zones: no path on the planes gets through" in p.message
    # with a gap in it no such thing is said
    from psoba.blocked import walled

    gap = WALL.replace("radius = 150.0", "radius = 90.0")
    enc = Encoding(load_scene(str(write_scene(gap, name="gap.toml"))), 10)
    lim = Limits.of(enc.scene, SMALL.cost, 1.0, plane_spacing_m(enc.scene, 10))
    assert walled(enc.scene, enc, lim) == ""


def test_the_repair_gives_up_at_the_first_iteration_without_progress(write_scene, monkeypatch):
    from psoba import repair

    monkeypatch.setattr(repair, "impossible", lambda *a: "")  # as if the wall were not known
    sc = load_scene(str(write_scene(WALL)))
    p = plan(sc, "psoba", SMALL, rng=1)
    assert not p.feasible and not p.repaired
    # it stopped in a few iterations, not after 4 rounds of 60
    assert "gave up: SLSQP iteration" in p.repair_message and "no progress" in p.repair_message
    assert p.repair_nfev < 1000
    # the message names what blocks it, the constraint with the largest violation left
    assert "blocked by the no-fly zones (the largest violation left" in p.message
    # here the terrain, not the corridor, ends the search across the track: no word of it
    assert "corridor" not in p.message


def test_no_progress_is_a_stated_criterion():
    from psoba.repair import STALL_FLOOR, STALL_REL, stalled

    assert stalled(5313.5, 5313.5 * (1 + 0.5 * STALL_REL))
    assert not stalled(4.8, 6.2)  # an iteration that moves the violation, even up, explores
    assert not stalled(1e-15, 1e-15) and STALL_FLOOR > 1e-15  # rounding left near 0
    assert not stalled(2.0, 0.0)


def test_the_corridor_is_named_when_it_and_not_the_terrain_bounds_the_search(write_scene):
    # a wall of buildings taller than the ceiling across the corridor, open 500 m to the left,
    # beyond the corridor's 190 m (0.5 · 380 m)
    text = OPEN.replace("extent = [400.0, 200.0]", "extent = [400.0, 1000.0]") + (
        "[[buildings]]\ncenter = [200.0, 250.0]\nsize = [20.0, 500.0, 200.0]\n"
    )
    sc = load_scene(str(write_scene(text)))
    p = plan(sc, "psoba", SMALL, rng=1)
    assert not p.feasible
    assert "blocked by the buildings" in p.message
    assert "confined to the encoding's corridor, 0.5·|SE_h| = 190 m" in p.message
    assert "beyond it on the left" in p.message
    assert p.message.count("confined to the encoding's corridor") == 1


def test_a_wall_known_before_planning_ends_the_replanning(write_scene):
    from validation.replan import replanned

    o = replanned(load_scene(str(write_scene(WALL))), "psoba", 1, SMALL, replan=3)
    (e,) = [a.entry for a in o.attempts]
    assert e["outcome"].startswith("not replanned: a limit no path can meet: every point")


def test_a_replan_that_plans_the_same_path_again_is_not_flown_and_stops(write_scene, monkeypatch):
    from validation import pipeline, replan
    from validation.replan import attempt_seed, replanned

    monkeypatch.setattr(replan, "_impossible", lambda setup: None)  # replan all the same
    sc = load_scene(str(write_scene(WALL)))
    judged = []
    real = pipeline.judge

    def judge(scene, p, *a, **kw):
        judged.append(p)
        return real(scene, p, *a, **kw)

    monkeypatch.setattr(pipeline, "judge", judge)
    o = replanned(sc, "psoba", 1, SMALL, replan=3, sensors="ideal")
    entries = [a.entry for a in o.attempts]
    assert [e["seed"] for e in entries] == [attempt_seed(1, k) for k in range(len(entries))]
    *own, last = o.attempts
    j = last.entry["same_as"]
    assert j is not None and np.array_equal(last.plan.nodes, o.attempts[j].plan.nodes)
    assert f"found attempt {j}'s path again" in last.entry["outcome"]
    assert "not replanned" in last.entry["outcome"] and not last.entry["chosen"]
    assert len(judged) == len(own)  # the repeated path was not judged (or flown) again
    for i, a in enumerate(own):  # every attempt judged planned a path of its own
        assert a.entry["same_as"] is None
        assert not any(np.array_equal(a.plan.nodes, b.plan.nodes) for b in own[:i])


def test_a_take_off_inside_a_zone_covering_the_map_is_refused_when_read(write_scene):
    whole = WALL.replace("radius = 150.0", "radius = 1000.0")
    with pytest.raises(InputError, match=r"mission\.start.*inside a no-fly zone"):
        load_scene(str(write_scene(whole)))
    block = OPEN + "[[buildings]]\ncenter = [200.0, 100.0]\nsize = [500.0, 500.0, 20.0]\n"
    with pytest.raises(InputError, match=r"mission\.start.*inside a building"):
        load_scene(str(write_scene(block, name="block.toml")))


# ------------------------------------------------------------------ the pack's charge


@pytest.mark.parametrize("soc", ["0.25", "0.1"])
def test_a_charge_at_or_below_the_reserve_is_refused_before_planning(write_scene, capsys, soc):
    from validation.pipeline import run

    path = write_scene(OPEN + f"[vehicle]\nbattery_soc = {soc}\n")
    out = path.parent / "out"
    assert cli.main(["--scene", str(path), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"battery_soc = {float(soc):g}" in err and "0.25 landing reserve" in err
    assert not out.exists()
    with pytest.raises(InputError, match=r"at or below the 0\.25 landing reserve"):
        run(load_scene(str(path)), params=SMALL)


def test_a_flown_campaign_refuses_a_charge_at_or_below_the_reserve_up_front(write_scene, capsys):
    path = write_scene(OPEN + "[vehicle]\nbattery_soc = 0.2\n")
    out = path.parent / "camp"
    argv = ["campaign", "--scene", str(path), "--runs", "2", "--quiet", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "0.25 landing reserve" in err
    assert not out.exists()


def _drained_log(status_name="COMPLETED"):
    from flightsim.sim import ExitStatus

    return SimpleNamespace(
        t=np.arange(3.0),
        battery_soc=np.array([0.3, 0.25, 0.2]),
        energy_used_wh=10.0,
        battery_remaining_frac=0.2,
        status=getattr(ExitStatus, status_name),
    )


def test_a_drained_pack_is_named_as_the_energy_limit():
    from validation.flown import energy_limit

    words = energy_limit(_drained_log(), 0.25)
    # 10 Wh for 10 % of the pack; 5 % above the reserve at take-off: 5 Wh
    assert "used 10.0 Wh (10% of the pack's charge)" in words
    assert "≈ 5.0 Wh above the 25% landing reserve" in words and "charge of 30%" in words
    empty = energy_limit(_drained_log("BATTERY_EMPTY"), 0.25)
    assert "ran the pack empty in the air after 10.0 Wh" in empty


def test_the_replan_for_a_drained_pack_names_the_energy_limit():
    from validation.checks import FlyLimits
    from validation.replan_changes import Failure, Setup, change

    sc = load_scene("paper")
    setup = Setup(sc, PlanParams(), 10.0)
    f = Failure("battery_reserve", "nominal", 0.2, 0.25, 2.0, (0.0, 0.0, 0.0), 90.0)
    o = SimpleNamespace(plan=SimpleNamespace(length_m=100.0), log=_drained_log(),
                        limits=FlyLimits(), wind=sc.wind)  # fmt: skip
    _, (c,), limit = change(setup, [f], [], o)
    assert limit is None and c["kind"] == "energy_weights"
    assert "used 10.0 Wh" in c["reason"] and "above the 25% landing reserve" in c["reason"]
    assert c["reason"].endswith("more weight on length and climb, for less energy")


# ------------------------------------------------------------------ empty names


@pytest.mark.parametrize(
    ("table", "known"),
    [
        (
            '[vehicle]\nmodel = ""\n',
            "vehicle.model: unknown vehicle ''; known vehicles: f450, m300class",
        ),
        ('[sensors]\nprofile = ""\n', "sensors.profile: unknown sensor profile '' (known: ideal"),
    ],
)
def test_an_empty_vehicle_or_sensor_name_in_a_scene_is_refused(write_scene, capsys, table, known):
    path = write_scene(OPEN + table)
    out = path.parent / "out"
    assert cli.main(["--scene", str(path), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and known in err and str(path) in err
    assert not out.exists()


def test_a_scene_without_the_names_flies_the_defaults(write_scene):
    from flightsim.parts import scene_loadout
    from validation.pipeline import scene_sensors

    sc = load_scene(str(write_scene(OPEN + "[vehicle]\npayload_kg = 0.0\n[sensors]\n")))
    assert sc.vehicle.model is None and sc.sensors.profile is None
    assert scene_loadout(sc).spec.name == "f450" and scene_sensors(sc).name == "standard"


# ------------------------------------------------------------------ the standing limit


def test_the_standing_limit_has_one_source():
    from flightsim import exits
    from psoba.scene_ranges import MAX_STANDING_SLOPE_DEG

    assert exits.TOUCHDOWN_MAX_LEAN_RAD == math.radians(MAX_STANDING_SLOPE_DEG) == math.pi / 6
    src = inspect.getsource(exits)
    assert "TOUCHDOWN_MAX_LEAN_RAD = math.radians(MAX_STANDING_SLOPE_DEG)" in src
