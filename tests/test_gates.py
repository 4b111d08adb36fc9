"""One gate engine for single runs and campaigns: the table of directions, bounds, baselines."""

import json
import math

import pytest

from psoba.errors import InputError
from psoba.optim import ALGORITHMS
from validation import cli, gates
from validation.campaign import SUMMARY_METRICS, CampaignGates, evaluate_campaign_gates
from validation.campaign.gates import metric_direction
from validation.gates import EITHER, HIGHER, LOWER, REPORT_METRICS, compare_baseline, direction

TOL = (0.5, 0.1)  # abs, rel
OLDS = (-3.0, 0.0, 12.5)


def _allowed(old):
    return TOL[0] + TOL[1] * abs(old)


def _moved(old, way, by):
    """``old`` moved by ``by`` towards better (by > 0) or worse (by < 0) for direction ``way``."""
    return old - by if way == LOWER else old + by


def _cases(old, way):
    """{what: (new value, whether it passes the baseline ``old`` with TOL)} for direction ``way``;
    with no better side (EITHER) a move beyond the tolerance fails up or down."""
    if way == EITHER:
        a = _allowed(old)
        return {
            "same": (old, True),
            "up, within": (old + 0.9 * a, True),
            "down, within": (old - 0.9 * a, True),
            "up, beyond": (old + 1.1 * a, False),
            "down, beyond": (old - 1.1 * a, False),
            "much lower": (old - 1e3, False),
        }
    return {
        "much better": (_moved(old, way, 1e3), True),
        "a little better": (_moved(old, way, 1e-3), True),
        "same": (old, True),
        "worse, within": (_moved(old, way, -0.9 * _allowed(old)), True),
        "worse, beyond": (_moved(old, way, -1.1 * _allowed(old)), False),
        "much worse": (_moved(old, way, -1e3), False),
    }


def _report(name, value):
    section, *rest = name.split(".")
    rep = {"scene": {"name": "s"}, "verdict": "unflyable", "plan": {}, "flight": {}}
    d = rep[section]
    for part in rest[:-1]:
        d = d.setdefault(part, {})
    d[rest[-1]] = value
    return rep


def test_every_gateable_metric_has_a_direction():
    for name in REPORT_METRICS:
        assert direction(name) in (LOWER, HIGHER, EITHER), name
    for alg in ("*", *ALGORITHMS):
        for m in SUMMARY_METRICS:
            assert metric_direction(alg, m) in (LOWER, HIGHER, EITHER), (alg, m)


@pytest.mark.parametrize(
    ("name", "way"),
    [
        ("flight.min_terrain_clearance_m", HIGHER),
        ("flight.min_obstacle_clearance_m", HIGHER),
        ("flight.max_cross_track_m", LOWER),
        ("flight.real_time_factor", HIGHER),
        ("plan.cost", LOWER),
        ("plan.cost_terms.collision", LOWER),
        ("flight.duration_s", EITHER),  # shorter: perhaps a flight that ended early
        ("plan.final_iteration", EITHER),  # earlier: perhaps a search that stalled
    ],
)
def test_single_run_directions(name, way):
    assert direction(name) == way


@pytest.mark.parametrize(
    ("metric", "way"),
    [
        ("flyable_rate", HIGHER),
        ("feasible_rate", HIGHER),
        ("failure_rate", LOWER),
        ("mean_cost", LOWER),
        ("mean_min_terrain_clearance_m", HIGHER),
        ("mean_max_cross_track_m", LOWER),
        ("mean_flight_time_s", EITHER),
        ("mean_final_iteration", EITHER),
        ("repaired_rate", LOWER),
    ],
)
def test_campaign_directions_follow_the_same_table(metric, way):
    assert metric_direction("psoba", metric) == way == metric_direction("*", metric)


def test_a_metric_without_a_direction_is_a_one_line_error():
    with pytest.raises(InputError) as e:
        direction("plan.colour")
    msg = str(e.value)
    assert "'plan.colour'" in msg and "DIRECTIONS" in msg and "\n" not in msg


@pytest.mark.parametrize("old", OLDS)
@pytest.mark.parametrize("name", REPORT_METRICS)
def test_single_run_baseline_better_never_fails_worse_beyond_tolerance_does(name, old):
    way = direction(name)
    base = _report(name, old)
    cases = _cases(old, way)
    for what, (new, passes) in cases.items():
        (c,) = compare_baseline(_report(name, new), base, {name: TOL})
        assert c.passed is passes, (what, new, c)


@pytest.mark.parametrize("old", OLDS)
@pytest.mark.parametrize("metric", SUMMARY_METRICS)
def test_campaign_baseline_better_never_fails_worse_beyond_tolerance_does(metric, old):
    way = metric_direction("psoba", metric)
    g = CampaignGates({}, {("*", metric): TOL})
    baseline = {"summary": {"algorithms": {"psoba": {metric: old}}}}
    cases = _cases(old, way)
    for what, (new, passes) in cases.items():
        summary = {"algorithms": {"psoba": {metric: new}}}
        (c,) = evaluate_campaign_gates(summary, g, baseline)
        assert c.passed is passes and c.name == f"baseline psoba.{metric}", (what, new, c)


def test_a_shorter_flight_than_the_baseline_fails_its_duration_tolerance():
    base = _report("flight.duration_s", 60.0)
    (c,) = compare_baseline(_report("flight.duration_s", 12.0), base, {"flight.duration_s": TOL})
    assert not c.passed and c.kind == "min" and c.limit == pytest.approx(60.0 - _allowed(60.0))
    (c,) = compare_baseline(_report("flight.duration_s", 90.0), base, {"flight.duration_s": TOL})
    assert not c.passed and c.kind == "max"


def test_no_baseline_value_is_skipped_and_a_lost_value_fails():
    base = _report("flight.max_tilt_deg", 10.0)
    assert compare_baseline(_report("plan.cost", 1.0), _report("plan.cost", None), None) == []
    (c,) = compare_baseline(_report("plan.cost", 1.0), base, {"flight.max_tilt_deg": TOL})
    assert not c.passed and c.detail == "missing in this run"
    g = CampaignGates({}, {("*", "mean_cost"): TOL})
    old = {"summary": {"algorithms": {"ba": {"mean_cost": 1.0}}}}
    (c,) = evaluate_campaign_gates({"algorithms": {"ba": {"mean_cost": math.nan}}}, g, old)
    assert not c.passed and c.detail == "missing in this campaign"


@pytest.mark.parametrize(
    ("base", "fragment"),
    [
        ({"ba": {"mean_cost": 1.0}}, "(it did not run PSOBA)"),
        ({"ba": {"mean_cost": 1.0}, "psoba": [1]}, "(it did not run PSOBA)"),
        ({"psoba": {"flyable_rate": 1.0}}, "its PSOBA has no mean_cost"),
        ({"psoba": {"mean_cost": math.nan}}, "(it holds NaN)"),
    ],
)
def test_a_campaign_baseline_without_a_compared_value_is_refused(base, fragment):
    g = CampaignGates({}, {("psoba", "mean_cost"): TOL})
    summary = {"algorithms": {"psoba": {"mean_cost": 9.0}}}
    with pytest.raises(InputError) as e:
        evaluate_campaign_gates(summary, g, {"summary": {"algorithms": base}})
    msg = str(e.value)
    assert '"psoba.mean_cost"' in msg and fragment in msg and "\n" not in msg, msg


def test_bounds_are_the_same_for_runs_and_campaigns(tmp_path):
    run_file = tmp_path / "run.toml"
    run_file.write_text('[gates]\n"flight.max_tilt_deg" = { min = 1, max = 20 }\n')
    campaign_file = tmp_path / "campaign.toml"
    campaign_file.write_text('[campaign]\n"*.mean_max_tilt_deg" = { min = 1, max = 20 }\n')
    from validation.campaign import load_campaign_gates

    cg = load_campaign_gates(campaign_file)
    rg = gates.load_gates(run_file)
    for v, passed in ((0.5, (False, True)), (10.0, (True, True)), (25.0, (True, False))):
        r = gates.evaluate_gates(_report("flight.max_tilt_deg", v), rg)
        c = evaluate_campaign_gates({"algorithms": {"ba": {"mean_max_tilt_deg": v}}}, cg, None)
        assert tuple(x.passed for x in r) == passed == tuple(x.passed for x in c)
        assert [x.name.removeprefix("gate ") for x in c] == [
            "ba.mean_max_tilt_deg ≥ 1",
            "ba.mean_max_tilt_deg ≤ 20",
        ]


def _exit_2(argv, capsys, *fragments):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    for f in fragments:
        assert f in err, err


def test_a_baseline_tolerance_on_a_metric_without_a_direction_exits_2(
    tmp_path, capsys, monkeypatch
):
    g = tmp_path / "g.toml"
    g.write_text('[baseline]\n"plan.nfev" = { rel = 0.1 }\n')
    monkeypatch.delitem(gates.DIRECTIONS, "*.nfev")
    out = tmp_path / "o"
    _exit_2(
        ["--scene", "paper", "--out", str(out), "--gates", str(g)],
        capsys,
        'baseline."plan.nfev"',
        "no direction",
        "min/max",
    )
    cg = tmp_path / "c.toml"
    cg.write_text('[baseline]\n"psoba.mean_nfev" = { rel = 0.1 }\n')
    _exit_2(
        ["campaign", "--scene", "paper", "--out", str(out), "--gates", str(cg)],
        capsys,
        'baseline."psoba.mean_nfev"',
        "no direction",
    )


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ('[baseline]\n"psoba.mean_nonsense" = { rel = 0.1 }\n', "unknown metric 'mean_nonsense'"),
        ('[baseline]\n"ga.mean_cost" = { rel = 0.1 }\n', "unknown algorithm 'ga'"),
        ('[baseline]\n"*.mean_cost" = { rel = -1 }\n', "≥ 0"),
        ('[baseline]\n"*.mean_cost" = { rel = true }\n', "rel = True"),
        ('[campaign]\n"*.flyable_rate" = { least = 1 }\n', "give { min"),
        ('[campaign]\n"*.flyable_rate" = { min = 1, max = 0 }\n', "swap them"),
        ('[campaign]\n"*.flyable_rate" = { min = "high" }\n', "not a finite number"),
        ("[gates]\n", "unknown table [gates]"),
    ],
)
def test_bad_campaign_gates_files(tmp_path, capsys, content, fragment):
    g = tmp_path / "g.toml"
    g.write_text(content)
    _exit_2(
        ["campaign", "--scene", "paper", "--out", str(tmp_path / "o"), "--gates", str(g)],
        capsys,
        fragment,
    )


@pytest.mark.parametrize(
    ("content", "extra", "fragment"),
    [
        ('[campaign]\n"pso.mean_cost" = { max = 1 }\n', [], "pso is not among this campaign's"),
        ('[campaign]\n"*.flyable_rate" = { min = 0.9 }\n', ["--no-fly"], "only plans (--no-fly)"),
        (
            '[campaign]\n"*.mean_max_tilt_deg" = { max = 30 }\n',
            ["--no-fly"],
            "only plans (--no-fly)",
        ),
        ('[campaign]\n"psoba.flyable_probability" = { min = 0.9 }\n', [], "give --dispersions"),
        ('[baseline]\n"*.mean_cost" = { rel = 0.05 }\n', [], "no --baseline campaign"),
    ],
)
def test_a_campaign_gate_it_cannot_measure_is_refused_before_its_runs(
    tmp_path, capsys, content, extra, fragment
):
    # once found only after the whole campaign, as a failed gate (exit 1)
    g = tmp_path / "g.toml"
    g.write_text(content)
    argv = ["campaign", "--scene", "paper", "--algorithms", "psoba,ba", *extra]
    _exit_2([*argv, "--out", str(tmp_path / "o"), "--gates", str(g)], capsys, fragment)
    assert not (tmp_path / "o").exists()


def test_a_plan_only_campaign_gates_its_planned_clearances():
    # a plan-only campaign measures the least clearances on its planned curves
    from validation.campaign.gates import FLOWN

    assert "mean_min_terrain_clearance_m" not in FLOWN
    assert "mean_min_obstacle_clearance_m" not in FLOWN and "mean_max_tilt_deg" in FLOWN


def test_baseline_tolerances_without_a_baseline_are_refused(tmp_path, capsys):
    # a CI command that lost its --baseline stayed green with nothing compared
    g = tmp_path / "g.toml"
    g.write_text('[baseline]\n"plan.cost" = { rel = 0.0 }\n')
    argv = ["--scene", "paper", "--out", str(tmp_path / "o"), "--gates", str(g)]
    _exit_2(argv, capsys, "[baseline] tolerances, but no --baseline report")
    assert not (tmp_path / "o").exists()


def test_a_campaign_baseline_of_another_scene_exits_2(tmp_path, capsys):
    b = tmp_path / "campaign.json"
    b.write_text(json.dumps({"format": 1, "spec": {"scene": "real_dem"}, "summary": {}}))
    _exit_2(
        ["campaign", "--scene", "paper", "--out", str(tmp_path / "o"), "--baseline", str(b)],
        capsys,
        "of scene 'real_dem'",
    )


def _campaign_baseline(tmp_path, algorithms) -> str:
    """A hand-written baseline campaign.json of ``paper`` with the summary ``algorithms``."""
    b = tmp_path / "base.json"
    doc = {"format": 1, "spec": {"scene": "paper"}, "summary": {"algorithms": algorithms}}
    b.write_text(json.dumps(doc))  # NaN is written as NaN, as campaign.json writes it
    return str(b)


@pytest.mark.parametrize(
    ("tolerance", "algorithms", "fragment"),
    [  # the baseline did not run the algorithm; it flew nothing; its value is NaN
        ('"psoba.mean_cost" = { rel = 0.05 }', {"ba": {"mean_cost": 0.3}}, "it did not run PSOBA"),
        (
            '"*.flyable_rate" = { abs = 0 }',
            {"ba": {"mean_cost": 0.3}, "psoba": {"mean_cost": 0.3}},
            '"ba.flyable_rate" (its BA has no flyable_rate',
        ),
        (
            '"*.feasible_rate" = { abs = 0 }',
            {"ba": {"feasible_rate": 1.0}, "psoba": {"feasible_rate": math.nan}},
            '"psoba.feasible_rate" (it holds NaN)',
        ),
    ],
)
def test_a_campaign_baseline_without_a_compared_value_exits_2(
    tmp_path, capsys, tolerance, algorithms, fragment
):
    g = tmp_path / "g.toml"
    g.write_text(f"[baseline]\n{tolerance}\n")
    base = _campaign_baseline(tmp_path, algorithms)
    argv = ["campaign", "--scene", "paper", "--algorithms", "ba,psoba", "--out"]
    argv += [str(tmp_path / "o"), "--gates", str(g), "--baseline", base]
    _exit_2(argv, capsys, base, fragment, "the baseline campaign has no number for")
    assert not (tmp_path / "o").exists()  # refused before any run
    full = {a: {"mean_cost": 0.3, "flyable_rate": 1.0, "feasible_rate": 1.0} for a in ALGORITHMS}
    from validation.campaign import load_campaign_baseline, load_campaign_gates

    ok = load_campaign_baseline(_campaign_baseline(tmp_path, full), "paper",
                                load_campaign_gates(g), ("ba", "psoba"))  # fmt: skip
    assert ok["summary"]["algorithms"] == full


def test_navigation_figures_can_be_gated_and_fail_without_navigation(tmp_path):
    f = tmp_path / "nav.toml"
    f.write_text('[gates]\n"flight.navigation.max_horizontal_error_m" = { max = 3.0 }\n')
    g = gates.load_gates(f)
    name = "flight.navigation.max_horizontal_error_m"
    assert direction(name) == LOWER
    assert [x.passed for x in gates.evaluate_gates(_report(name, 2.5), g)] == [True]
    assert [x.passed for x in gates.evaluate_gates(_report(name, 3.5), g)] == [False]
    # flown on the true state the report has no navigation block: the bound cannot hold
    ideal = {
        "scene": {"name": "s"},
        "verdict": "flyable",
        "plan": {},
        "flight": {"navigation": None},
    }
    assert [x.passed for x in gates.evaluate_gates(ideal, g)] == [False]


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("limits = 5\n", "limits is 5, not a table"),
        ("[[limits]]\nmax_tilt_deg = 30.0\n", "limits is an array of tables, not a table"),
        ('gates = "x"\n', "gates is 'x', not a table"),
        ("baseline = [1, 2]\n", "baseline is an array of tables, not a table"),
    ],
)
def test_a_gates_table_of_another_shape_is_one_line(tmp_path, content, fragment):
    g = tmp_path / "g.toml"
    g.write_text(content)
    with pytest.raises(InputError, match=fragment):
        gates.load_gates(g)


def _paper_baseline(tmp_path, change) -> str:
    """The committed paper baseline, changed by ``change`` (a function of the report)."""
    from pathlib import Path

    doc = json.loads((Path(__file__).parent / "baselines" / "paper.json").read_text())
    change(doc)
    p = tmp_path / "base.json"
    p.write_text(json.dumps(doc))
    return str(p)


STRICT = '[baseline]\n"plan.cost" = { rel = 0.0 }\n"flight.max_cross_track_m" = { abs = 0.0 }\n'


@pytest.mark.parametrize(
    ("change", "strict", "fragment"),
    [
        (lambda d: d.update(flight=None), True, '"flight.max_cross_track_m" (flight is null'),
        (lambda d: d.update(plan=[]), False, '"plan.cost" (plan is [], not a section)'),
        (lambda d: d.pop("plan"), False, '"plan.cost" (the baseline lacks it)'),
        (lambda d: d["plan"].update(cost="abc"), False, '"plan.cost" (it holds "abc")'),
        (lambda d: d["plan"].update(cost=math.nan), True, '"plan.cost" (it holds NaN)'),
        (
            lambda d: d["flight"].pop("max_cross_track_m"),
            True,
            'max_cross_track_m" (the baseline lacks',
        ),
        (
            lambda d: d["flight"].update(max_tilt_deg=True),
            False,
            '"flight.max_tilt_deg" (it holds true)',
        ),
    ],
)
def test_a_baseline_without_a_number_for_a_compared_metric_exits_2(
    tmp_path, capsys, change, strict, fragment
):
    base = _paper_baseline(tmp_path, change)
    argv = ["--scene", "paper", "--out", str(tmp_path / "o"), "--baseline", base]
    if strict:
        (tmp_path / "g.toml").write_text(STRICT)
        argv += ["--gates", str(tmp_path / "g.toml")]
    _exit_2(argv, capsys, fragment, "the baseline has no number for")
    assert not (tmp_path / "o" / "report.json").exists()


def test_a_baseline_that_did_not_measure_a_default_metric_still_compares_the_rest():
    base = json.loads(json.dumps({"scene": {"name": "s"}, "plan": {"cost": 1.0, "length_m": 2.0},
                                  "flight": None}))  # fmt: skip
    gates.check_baseline("b.json", base)  # a plan not flown: its flight metrics are not compared
    base["flight"] = {"min_obstacle_clearance_m": None}  # no obstacles: no figure
    with pytest.raises(InputError, match="min_terrain_clearance_m"):
        gates.check_baseline("b.json", base)


def test_the_thrust_and_yaw_figures_are_gate_metrics():
    # a lower share at the thrust cap and a lower yaw rate are better
    for name in ("flight.thrust_limit_frac", "flight.max_yaw_rate_deg_s"):
        assert name in REPORT_METRICS and direction(name) == LOWER


def test_a_gate_without_a_value_says_why():
    # it once said "(no flight?)" of a flight flown on ideal sensors or in a scene without obstacles
    from validation.gates import missing_reason

    flown = {"flight": {"navigation": None, "min_obstacle_clearance_m": None}}
    assert "not flown" in missing_reason({"flight": None}, "flight.max_tilt_deg")
    assert "ideal sensors" in missing_reason(flown, "flight.navigation.max_horizontal_error_m")
    assert "no obstacles" in missing_reason(flown, "flight.min_obstacle_clearance_m")
    assert "did not measure" in missing_reason(flown, "flight.max_yaw_rate_dps")


def test_a_min_and_a_max_gate_of_one_value_have_their_own_ids():
    import pathlib
    import tempfile

    from validation.gates import evaluate_gates, load_gates

    with tempfile.TemporaryDirectory() as d:
        g = pathlib.Path(d) / "g.toml"
        g.write_text(
            '[gates]\n"plan.length_m" = { min = 157.3, max = 157.3 }\n"plan.cost" = { min = -1 }\n'
        )
        results = evaluate_gates({"plan": {"length_m": 157.3, "cost": 0.3}}, load_gates(g))
    ids = [r.id for r in results]
    assert len(set(ids)) == len(ids) == 3 and "gate_plan_cost_ge_minus_1" in ids, ids
