"""The repair: a broken path pulled back inside every limit by SLSQP on its control points, and
the reason when no path can be."""

from dataclasses import replace

import numpy as np
import pytest

from psoba.bspline import SplineBasis
from psoba.constraints import Limits, measure, obstacle_distances
from psoba.cost import CostModel
from psoba.encoding import Encoding
from psoba.errors import InputError
from psoba.manoeuvre import curve_manoeuvres, plane_spacing_m
from psoba.planner import PlanParams, plan
from psoba.repair import RepairParams, impossible, repair
from psoba.scene import Airspace, load_scene

N = 20  # nodes: a quick repair


@pytest.fixture(scope="module")
def paper():
    return load_scene("paper")


def _setup(scene, margin=1.0):
    enc = Encoding(scene, N)
    model = CostModel(scene, N, obstacle_margin_m=margin)
    lim = Limits.of(scene, PlanParams().cost, margin, plane_spacing_m(scene, N))
    return enc, model, lim


def _measure(scene, nodes, lim):
    curve = SplineBasis.build(len(nodes), 3, 1000).curve(nodes)
    return measure(scene, curve, curve_manoeuvres(nodes, 3, lim.spacing_m), lim)


def test_a_broken_plan_is_pulled_back_inside_every_limit(paper):
    good = plan(paper, "ba", PlanParams(pop=20, iterations=10, n_nodes=N, constraints="hard"), 0)
    enc, model, lim = _setup(paper)
    broken = good.nodes.copy()
    broken[8:11, 2] += np.array([10.0, 20.0, 10.0])  # a spike: climbs and dives past 30°
    before = _measure(paper, broken, lim)
    assert any(b.constraint == "pitch" for b in before.breaches) and before.total > 0
    r = repair(paper, enc, model, broken, lim)
    assert r.repaired and r.after.total == 0.0 and r.before.total == before.total, r.message
    assert r.message.startswith("repaired") and r.nfev > 0 and r.nit > 0 and r.time_s > 0
    again = _measure(paper, r.nodes, lim)  # the plan's own measure agrees
    assert again.ok, again.describe()
    cm = curve_manoeuvres(r.nodes, 3, lim.spacing_m)
    assert cm.max_pitch_deg <= 30.0 + 1e-6 and cm.max_turn_deg <= 60.0 + 1e-6
    curve = SplineBasis.build(N + 2, 3, 1000).curve(r.nodes)
    assert np.all(paper.terrain.clearance(curve) >= 0.5 - 1e-6)
    for d in obstacle_distances(paper, curve).values():
        assert d.min() >= 1.0 - 1e-6  # the margin kept
    # the nodes stay on their planes, the ends where they were
    np.testing.assert_allclose(enc.decode(enc.encode(r.nodes[None]))[0], r.nodes, atol=1e-9)
    np.testing.assert_array_equal(r.nodes[[0, -1]], broken[[0, -1]])
    # a path within every limit is left as it is
    again = repair(paper, enc, model, r.nodes, lim)
    assert again.repaired and again.nit == 0 and "nothing to repair" in again.message
    np.testing.assert_array_equal(again.nodes, r.nodes)


def test_a_ceiling_below_the_clearance_band_cannot_be_met_and_it_says_so(paper):
    low = replace(paper, airspace=Airspace(ceiling_agl_m=0.4, min_clearance_m=0.5))
    enc, model, lim = _setup(low)
    nodes = enc.straight()
    r = repair(low, enc, model, nodes, lim)
    assert not r.repaired and r.nit == 0
    assert "no path can keep the limits" in r.message and "ceiling (0.4 m" in r.message
    assert "minimum clearance (0.5 m)" in r.message and r.after.total > 0
    np.testing.assert_array_equal(r.nodes, nodes)  # nothing better found: the start
    assert any(b.constraint == "ceiling" for b in r.after.breaches)


STEEP = """
name = "steep"
[terrain]
extent = [100.0, 100.0]
cell = 5.0
base = 0.0
[mission]
start = [45.0, 50.0, 5.0]
goal = [55.0, 50.0, 60.0]
[airspace]
min_clearance = 1.0
"""


def test_a_goal_steeper_than_the_pitch_limit_is_refused_with_the_numbers(write_scene):
    sc = load_scene(str(write_scene(STEEP)))
    p = plan(sc, "ba", PlanParams(pop=12, iterations=3, constraints="hard"), rng=0)
    assert p.feasible and not p.manoeuvre_ok  # clear of everything, but too steep
    assert not p.repaired and p.violation > 0 and p.violation_before >= p.violation
    assert (
        "pitch limit" in p.repair_message and "55.0 m above the take-off point" in p.repair_message
    )
    assert any(b.constraint == "pitch" for b in p.breaches) and p.repair_message in p.message
    enc = Encoding(sc, p.params.n_nodes)
    lim = Limits.of(sc, p.params.cost, 1.0, plane_spacing_m(sc, p.params.n_nodes))
    assert "climb at" in impossible(sc, enc, lim)
    # and a goal the planes can reach at the limit is not refused
    gentle = load_scene(str(write_scene(STEEP.replace("60.0]", "9.0]"), name="gentle.toml")))
    assert impossible(gentle, Encoding(gentle, p.params.n_nodes), lim) == ""


def test_the_report_carries_the_repair(write_scene):
    from validation.pipeline import judge

    # zones that touch: a wall the margin closes, too thin where they meet for the planes' grid
    # (psoba.blocked.walled) to prove it, so the repair runs and fails
    wall = "".join(
        f"\n[[no_fly]]\ncenter = [50.0, {y:.1f}]\nradius = 10.0\n" for y in (10, 30, 50, 70, 90)
    )
    text = STEEP.replace("goal = [55.0, 50.0, 60.0]", "goal = [90.0, 50.0, 5.0]")
    text = text.replace("start = [45.0, 50.0, 5.0]", "start = [10.0, 50.0, 5.0]") + wall
    sc = load_scene(str(write_scene(text)))
    params = PlanParams(
        pop=12, iterations=3, n_nodes=N, constraints="hard", repair=RepairParams(rounds=1)
    )
    p = plan(sc, "psoba", params, rng=0)
    assert not p.feasible and not p.repaired and p.repair_nfev > 0 and p.repair_time_s > 0
    assert "cannot repair" in p.repair_message and "no-fly" in p.repair_message
    report = judge(sc, p).report["plan"]  # not flown: infeasible
    assert report["constraints"] == "hard" and report["obstacle_margin_m"] == 1.0
    assert report["repaired"] is False and report["violation"] == p.violation > 0
    assert (
        report["violation_before"] == p.violation_before and report["repair_nfev"] == p.repair_nfev
    )
    assert report["repair_message"] == p.repair_message and report["breaches"]


def test_repair_params_are_checked():
    for bad in ({"max_iterations": 0}, {"rounds": 1.5}, {"max_time_s": 0.0}, {"band": -1.0},
                {"max_evaluations": True}, {"polish": 1}):  # fmt: skip
        with pytest.raises(InputError):
            RepairParams(**bad)
