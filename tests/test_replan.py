"""Replanning from the flight's verdict: the loop, its changes, the report, the campaign, bad input."""

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from psoba.errors import InputError
from psoba.planner import PlanParams, plan
from psoba.scene import builtin_scene_path, load_scene
from validation import cli
from validation.campaign.run import CampaignSpec, run_one
from validation.checks import FlyLimits
from validation.recording_attempts import write_attempts
from validation.replan import attempt_seed, failures_of
from validation.replan_changes import Failure, Setup, change

SMALL = PlanParams(n_nodes=10, pop=10, iterations=3)


def test_attempt_seeds_are_the_runs_first_then_drawn_from_it():
    assert attempt_seed(7, 0) == 7
    seeds = [attempt_seed(7, k) for k in range(1, 4)]
    assert seeds == [attempt_seed(7, k) for k in range(1, 4)]  # deterministic
    assert len(set(seeds)) == 3 and 7 not in seeds
    assert attempt_seed(8, 1) != attempt_seed(7, 1)


def test_a_warm_start_is_the_initial_populations_first_member():
    sc = load_scene("paper")
    first = plan(sc, "psoba", PlanParams(n_nodes=10, pop=10, iterations=40), rng=1)
    params = PlanParams(n_nodes=10, pop=10, iterations=3)
    cold = plan(sc, "psoba", params, rng=2)
    assert first.cost < cold.history[0]  # the earlier plan is better than a cold start
    again = plan(sc, "psoba", params, rng=2, warm_start=first.nodes)
    # the initial population holds the previous best: it starts from its cost
    assert again.history[0] == pytest.approx(first.cost, rel=1e-9)
    assert again.cost <= first.cost + 1e-12
    with pytest.raises(InputError, match="warm_start has shape"):
        plan(sc, "psoba", first.params, rng=2, warm_start=first.nodes[:-1])


def _outcome(sc, steady=(0.0, 0.0, 0.0)):
    p = plan(sc, "psoba", SMALL, rng=1)
    return SimpleNamespace(
        plan=p, scene=sc, wind=SimpleNamespace(steady_mps=steady), limits=FlyLimits()
    )


def _failure(check, value, limit, where=(50.0, 50.0, 20.0)):
    return Failure(check, "nominal", value, limit, 12.0, where, 80.0)


def test_changes_say_what_and_why_and_which_limit_no_path_meets():
    sc = load_scene("paper")
    o = _outcome(sc)
    setup = Setup(sc, o.plan.params, 5.0)
    new, changes, limit = change(setup, [_failure("flown_building_distance", -0.4, 0.0)], [], o)
    assert limit is None and [c["kind"] for c in changes] == ["obstacle_margin"]
    c = changes[0]
    assert c["old"] == 0.0 and c["new"] > 0.4 and new.params.margin_m == c["new"]  # soft: 0 m
    assert (
        "flown_building_distance failed by 0.4" in c["reason"] and c["stretch"]["worst_at_m"] == 80
    )
    # a second failure of the same check: the speed is lowered next
    _, again, _ = change(new, [_failure("flown_building_distance", -0.1, 0.0)], changes, o)
    assert again[0]["kind"] == "cruise_speed" and again[0]["new"] < 5.0
    # a turn limit tightened for tilt in a turn, a pitch limit for a climb rate
    _, ch, _ = change(setup, [_failure("flown_tilt", 40.0, 35.0, where=None)], [], o)
    assert ch[0]["kind"] == "turn_limit" and ch[0]["new"] < ch[0]["old"] == 60.0
    _, ch, _ = change(setup, [_failure("battery_reserve", 0.2, 0.25)], [], o)
    assert ch[0]["kind"] == "energy_weights" and ch[0]["new"]["fuel"] > ch[0]["old"]["fuel"]
    # the plan's own checks: soft constraints become hard ones; with hard ones, another seed
    pitch = Failure("path_pitch", "nominal", 34.0, 30.0, None, None, None)
    new, ch, _ = change(setup, [pitch], [], o)
    assert [(c["kind"], c["old"], c["new"]) for c in ch] == [("constraints", "soft", "hard")]
    assert new.params.constraints == "hard" and new.params.margin_m == 1.0
    _, ch, _ = change(new, [pitch], ch, o)
    assert [c["kind"] for c in ch] == ["reseed"]
    # a clearance that would reach the ceiling: no path can meet it, said precisely
    _, _, limit = change(setup, [_failure("flown_terrain_clearance", -29.0, 0.25)], [], o)
    assert limit.startswith("terrain clearance:") and "60 m ceiling" in limit
    # a steady wind above the vehicle's limit at the lowest height a path may fly: none meets it
    windy = _outcome(sc, steady=(15.0, 0.0, 0.0))
    _, _, limit = change(setup, [_failure("mean_wind", 15.0, 10.0)], [], windy)
    assert "15 m/s (at 10 m)" in limit and "0.5 m clearance" in limit and "10 m/s limit" in limit
    # 12 m/s at 10 m is 8.6 m/s 1 m up (the power law): flying low is the answer there
    windy = _outcome(sc, steady=(12.0, 0.0, 0.0))
    _, ch, limit = change(setup, [_failure("mean_wind", 12.0, 10.0)], [], windy)
    assert limit is None and [c["kind"] for c in ch] == ["altitude_weight"]
    # and 9 m/s at 10 m, under the 10 m/s limit, is 11 m/s 40 m up: no path above 40 m meets it
    high = Setup(
        replace(sc, airspace=replace(sc.airspace, min_clearance_m=40.0)), o.plan.params, 5.0
    )
    windy = _outcome(sc, steady=(9.0, 0.0, 0.0))
    _, _, limit = change(high, [_failure("mean_wind", 11.0, 10.0)], [], windy)
    assert limit is not None and "blows at 11 m/s at the 40 m clearance" in limit, limit
    _, ch, limit = change(setup, [_failure("mean_wind", 11.0, 10.0)], [], windy)
    assert limit is None and [c["kind"] for c in ch] == ["altitude_weight"]
    # a gust held 90 s blows as hard at every height: flying lower cannot answer it
    from psoba.scene import Gust

    gust = Gust(
        start_s=30.0, rise_s=5.0, hold_s=90.0, magnitude_mps=12.0, direction=(0.0, 1.0, 0.0)
    )
    gusty = _outcome(sc)
    gusty.wind = SimpleNamespace(steady_mps=(0.0, 0.0, 0.0), gusts=(gust,))
    _, _, limit = change(setup, [_failure("mean_wind", 12.0, 10.0)], [], gusty)
    assert limit is not None and "a gust held a minute or more blows 12 m/s" in limit, limit
    late = SimpleNamespace(steady_mps=(0.0, 0.0, 0.0), gusts=(replace(gust, start_s=1e5),))
    gusty.wind = late  # after the flight's end: not met
    gusty.log = SimpleNamespace(t=np.array([0.0, 400.0]))
    _, ch, limit = change(setup, [_failure("mean_wind", 12.0, 10.0)], [], gusty)
    assert limit is None and [c["kind"] for c in ch] == ["altitude_weight"]
    del gusty.log
    short = replace(gust, hold_s=20.0)  # 30 s in all: the sustained minute is not all gust
    gusty.wind = SimpleNamespace(steady_mps=(0.0, 0.0, 0.0), gusts=(short,))
    _, ch, limit = change(setup, [_failure("mean_wind", 10.5, 10.0)], [], gusty)
    assert limit is None and [c["kind"] for c in ch] == ["altitude_weight"]


def test_checks_the_plan_cannot_act_on_do_not_replan():
    failed = SimpleNamespace(id="goal_reached", passed=False, value=5.0, limit=2.0, where=None)
    o = SimpleNamespace(
        checks=[failed], robustness=None, plan=SimpleNamespace(curve=np.zeros((2, 3)))
    )
    assert failures_of(o) == []
    o.robustness = SimpleNamespace(block={"failures": {"battery_reserve": 2, "goal_reached": 1}})
    (f,) = failures_of(o)
    assert f.check == "battery_reserve" and f.source == "dispersions" and f.count == 2


def test_earlier_plans_are_logged_faded_on_their_own_entity():
    logged = []
    rec = SimpleNamespace(log=lambda path, *a, **k: logged.append(path))
    curve = np.zeros((5, 3))
    entry = {"index": 0, "chosen": False, "verdict": "unflyable", "outcome": "replanned: …",
             "actionable": [{"check": "cross_track", "where_m": [1.0, 2.0, 3.0]}]}  # fmt: skip
    o = SimpleNamespace(
        scene=SimpleNamespace(terrain=SimpleNamespace(width_m=100.0)),
        attempts=[SimpleNamespace(plan=SimpleNamespace(curve=curve), entry=entry),
                  SimpleNamespace(plan=SimpleNamespace(curve=curve),
                                  entry={**entry, "index": 1, "chosen": True})],
    )  # fmt: skip
    write_attempts(rec, o)
    assert logged == ["world/attempts/0/plan", "world/attempts/0/worst"]


@pytest.mark.parametrize("bad", ["-1", "abc", "true", "1.5", "21"])
@pytest.mark.parametrize("sub", [[], ["campaign"]])
def test_bad_replan_values_are_one_line_exit_2(bad, sub, capsys, tmp_path):
    code = cli.main([*sub, "--scene", "paper", "--replan", bad, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--replan" in err


def test_campaign_spec_refuses_a_bad_replan():
    for bad in (-1, True, 1.5, 21):
        with pytest.raises(InputError, match="--replan"):
            CampaignSpec("paper", replan=bad)


def _standard_paper(tmp_path: Path) -> Path:
    """The paper's scene flown on standard sensors (a GNSS without RTK, about 1 m of error)
    instead of its RTK: its 0.5 m clearance is then less than the navigation's error."""
    text = builtin_scene_path("paper").read_text()
    assert 'profile = "rtk"' in text
    p = tmp_path / "standard.toml"
    p.write_text(text.replace('profile = "rtk"', 'profile = "standard"'))
    return p


@pytest.mark.slow
def test_a_plan_that_fails_in_flight_is_replanned(tmp_path, capsys):
    scene = _standard_paper(tmp_path)
    args = ["--scene", str(scene), "--pop", "40", "--iterations", "30", "--no-recording"]
    assert cli.main([*args, "--replan", "0", "--quiet", "--out", str(tmp_path / "off")]) == 1
    off = json.loads((tmp_path / "off" / "report.json").read_text())
    assert len(off["attempts"]) == 1 and off["attempts"][0]["chosen"]
    assert "flown_terrain_clearance" in off["attempts"][0]["failed"]
    assert off["attempts"][0]["outcome"].startswith("not replanned (--replan 0): ")

    assert cli.main([*args, "--out", str(tmp_path / "on")]) == 0
    printed = capsys.readouterr().out
    assert "attempt 0  seed 1: unflyable; replanned: flown_terrain_clearance failed" in printed
    r = json.loads((tmp_path / "on" / "report.json").read_text())
    first, *rest = r["attempts"]
    # attempt 0 is today's run: the same plan and verdict as with --replan 0
    assert first["plan"] == off["attempts"][0]["plan"] and first["verdict"] == "unflyable"
    (f,) = [f for f in first["actionable"] if f["check"] == "flown_terrain_clearance"]
    assert f["source"] == "nominal" and len(f["where_m"]) == 3 and f["along_track_m"] > 0
    assert f["t_s"] > 0
    last = rest[-1]
    assert last["chosen"] and last["flyable"] and r["verdict"] == "flyable"
    assert last["seed"] == attempt_seed(1, last["index"]) and last["flight_seed"] == 1
    (c,) = rest[0]["changes"]
    assert c["kind"] == "clearance" and c["old"] == 0.5 and c["new"] > 0.5
    assert rest[0]["setup"]["min_clearance_m"] == c["new"]
    assert r["plan"]["cost"] == last["plan"]["cost"] and r["exit_code"] == 0


@pytest.mark.slow
def test_campaign_rows_say_flyable_first_and_after_replanning():
    task = {"scene": "paper", "algorithm": "psoba", "run": 0, "seed": 3, "fly": True,
            "wind": None, "pop": 10, "iterations": 3, "nodes": 10, "constraints": "hard"}  # fmt: skip
    off = run_one({**task, "replan": 0})
    assert off["status"] == "ok" and off["attempts"] == 1
    assert off["flyable_first"] == off["flyable"]
    # --replan 0 is the campaign without replanning: the same plan and verdict as before it
    from validation.pipeline import judge

    sc = load_scene("paper")
    p = plan(sc, "psoba", PlanParams(n_nodes=10, pop=10, iterations=3, constraints="hard"), rng=3)
    assert off["cost"] == p.cost and off["flyable"] == (judge(sc, p, 3).verdict == "flyable")
    on = run_one({**task, "replan": 2})
    assert on["flyable_first"] == off["flyable"] and 1 <= on["attempts"] <= 3
    assert on["attempts"] == 1 or on["replan_outcome"].startswith("replanned")
    # the row's plan_time_s and nfev are the first plan's; the totals count every plan made
    assert off["nfev_total"] == off["nfev"] and off["plan_time_total_s"] == off["plan_time_s"]
    assert on["nfev_total"] >= on["nfev"] and on["plan_time_total_s"] >= on["plan_time_s"]
    if on["attempts"] == 1:
        assert on["nfev_total"] == on["nfev"]


def _scripted_loop(monkeypatch, failed_per_attempt, change_kind, disperse=None):
    """Run ``replanned`` on a small plan of ``paper`` with the flight replaced by a script: the
    real judged outcome of the first plan, its checks failing as ``failed_per_attempt`` says
    (check ids per attempt), and ``change`` replaced by one change of ``change_kind``."""
    from dataclasses import replace

    from validation import pipeline, replan

    sc = load_scene("paper")
    real = pipeline.judge(sc, plan(sc, "psoba", SMALL, rng=1), 1, sensors="ideal")
    speeds, plans = [], []
    script = iter(failed_per_attempt)

    def judge(scene, p, seed, wind, limits, speed, **kw):
        speeds.append(None if speed is None else speed.cruise_mps)
        failing = set(next(script))
        checks = tuple(replace(c, passed=c.id not in failing) for c in real.checks)
        return replace(real, plan=p, checks=checks, verdict="unflyable" if failing else "flyable")

    def planned(*a, **kw):
        plans.append(kw.get("warm_start"))
        return plan(*a, **kw)

    def one_change(setup, fails, history, o):
        f = fails[0]
        slower = replace(setup, cruise_mps=setup.cruise_mps * 0.8)
        return slower, [{"kind": change_kind, "check": f.check, "reason": "scripted"}], None

    monkeypatch.setattr(pipeline, "judge", judge)
    monkeypatch.setattr(replan, "plan", planned)
    monkeypatch.setattr(replan, "change", one_change)
    o = replan.replanned(
        sc, "psoba", 1, SMALL, replan=len(failed_per_attempt) - 1, disperse=disperse
    )
    return o, speeds, plans


def test_a_slower_speed_alone_flies_the_same_path_again(monkeypatch):
    o, speeds, plans = _scripted_loop(monkeypatch, [["cross_track"], []], "cruise_speed")
    assert len(plans) == 1  # planned once: the second attempt flies the first path, slower
    assert o.attempts[1].plan is o.attempts[0].plan
    cruise = load_scene("paper").mission.cruise_speed_mps
    assert speeds[0] is None and speeds[1] == pytest.approx(0.8 * cruise)
    assert o.attempts[1].entry["chosen"] and o.verdict == "flyable"


def test_a_path_change_plans_again_from_the_previous_best(monkeypatch):
    o, _, plans = _scripted_loop(monkeypatch, [["cross_track"], []], "obstacle_margin")
    assert len(plans) == 2 and plans[0] is None
    assert np.array_equal(plans[1], o.attempts[0].plan.nodes)


def test_with_none_flyable_the_outcome_is_the_flown_attempt_failing_fewest(monkeypatch):
    script = [["cross_track", "flown_tilt"], ["cross_track"], ["cross_track", "flown_tilt"]]
    o, _, _ = _scripted_loop(monkeypatch, script, "obstacle_margin")
    chosen = [a.entry["chosen"] for a in o.attempts]
    assert chosen == [False, True, False] and o.verdict == "unflyable"
    assert o.attempts[-1].entry["outcome"].startswith("out of attempts")


def test_a_replanned_plans_dispersed_flights_are_fresh_draws(monkeypatch):
    """Attempt 0 draws its dispersed flights from the run's seed; a later attempt, changed for
    those flights' failures, is judged on draws of its own, recorded in its entry."""
    from validation import replan

    seeds = []

    def disperse(o, seed):
        seeds.append(seed)
        return o

    script = [["cross_track"], ["cross_track"], []]
    o, _, _ = _scripted_loop(monkeypatch, script, "obstacle_margin", disperse)
    assert seeds[0] == 1 and len(set(seeds)) == 3  # the run's, then two fresh ones
    assert seeds == [replan.dispersion_seed(1, k) for k in range(3)]
    assert seeds[1] != replan.attempt_seed(1, 1)  # apart from the planner's stream
    assert [a.entry["dispersion_seed"] for a in o.attempts] == seeds
    assert replan.dispersion_seed(1, 2) == replan.dispersion_seed(1, 2)  # the same, again


def test_the_provenance_names_the_seed_of_the_plan_reported(monkeypatch):
    """After a replan the reported plan was drawn with its attempt's seed (from a warm start),
    not the run's: the provenance says which, and which attempt."""
    from validation import replan
    from validation.dossier_provenance import provenance

    o, _, _ = _scripted_loop(monkeypatch, [["cross_track"], []], "obstacle_margin")
    seeds = provenance(o)["seeds"]
    assert seeds["planner"] == replan.attempt_seed(1, 1) == o.attempts[1].entry["seed"]
    assert seeds["planner_attempt"] == 1 and seeds["turbulence"] == 1
    monkeypatch.undo()  # the scripted parts back to the real ones, to script them again
    first, _, _ = _scripted_loop(monkeypatch, [[]], "obstacle_margin")
    assert provenance(first)["seeds"]["planner"] == 1
    assert provenance(first)["seeds"]["planner_attempt"] == 0
