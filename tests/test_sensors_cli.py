"""Sensors on the validation side: the --sensors flag, the scene's [sensors] table, the report's
`sensors` and `flight.navigation`, the summary, the recording's navigation entities, bad input."""

import contextlib
import io
import json

import numpy as np
import pytest

from flightsim.sensors import SENSOR_PROFILES, sensor_profile
from flightsim.sim import fly
from flightsim.trajectory import SpeedLimits
from psoba.errors import InputError, SceneError
from psoba.planner import plan
from psoba.scene import load_scene
from validation import cli
from validation.pipeline import flight_path, flight_reference, judge, scene_sensors

NAV_KEYS = {
    "rms_position_error_m",
    "max_horizontal_error_m",
    "max_vertical_error_m",
    "rms_velocity_error_mps",
    "max_attitude_error_deg",
    "nees_mean",
    "nees_in_bounds_frac",
    "nees_bounds",
    "beyond_3sigma_frac",
    "consistent",
}
SCENE = """
name = "flat"
[terrain]
extent = [400.0, 300.0]
cell = 10.0
[mission]
start = [50.0, 150.0, 20.0]
goal = [350.0, 150.0, 20.0]
"""


def _validate(*args):
    """validate ARGS: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(list(args))
    return code, out.getvalue(), err.getvalue()


def _scene(tmp_path, extra=""):
    path = tmp_path / "flat.toml"
    path.write_text(SCENE + extra)
    return path


def _entities(rrd):
    from rerun.chunk import RrdReader

    by = {}
    for c in RrdReader(str(rrd)).stream().to_chunks():
        by.setdefault(c.entity_path, []).append(c)
    return by


def _scalars(chunks):
    vals = []
    for c in chunks:
        batch = c.to_record_batch()
        if "Scalars:scalars" in batch.schema.names:  # not the series' static style
            vals += [v[0] for v in batch.column("Scalars:scalars").to_pylist()]
    return np.array(vals)


# ------------------------------------------------------------------ the profile chosen
def test_the_builtin_scenes_name_their_sensors_and_the_flag_comes_first():
    paper, real_dem = load_scene("paper"), load_scene("real_dem")
    assert paper.sensors.profile == "rtk" and real_dem.sensors.profile == "standard"
    assert scene_sensors(paper).name == "rtk"
    assert scene_sensors(real_dem).name == "standard"
    for name in SENSOR_PROFILES:
        assert scene_sensors(paper, name).name == name


def test_a_scene_without_sensors_flies_standard_and_its_table_is_read(tmp_path):
    plain = load_scene(_scene(tmp_path))
    assert plain.sensors.profile is None and scene_sensors(plain).name == "standard"
    own = load_scene(_scene(tmp_path, '[sensors]\nprofile = "degraded"\n'))
    assert scene_sensors(own).name == "degraded"
    assert scene_sensors(own, "ideal").ideal


@pytest.mark.parametrize(
    "table, words",
    [
        ("[sensors]\nprofile = 3\n", ["sensors.profile", "not a string"]),
        ('[sensors]\nmodel = "rtk"\n', ["sensors.model", "unknown key"]),
    ],
)
def test_a_bad_sensors_table_is_refused_when_read(tmp_path, table, words):
    with pytest.raises(SceneError) as exc:
        load_scene(_scene(tmp_path, table))
    msg = str(exc.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_an_unknown_profile_in_the_scene_names_the_file_the_key_and_the_known_ones(tmp_path):
    path = _scene(tmp_path, '[sensors]\nprofile = "gps"\n')
    with pytest.raises(InputError) as exc:
        scene_sensors(load_scene(path))
    msg = str(exc.value)
    assert str(path) in msg and "sensors.profile" in msg and "'gps'" in msg
    assert all(name in msg for name in SENSOR_PROFILES), msg


# ------------------------------------------------------------------ bad input: one line, exit 2, nothing written
@pytest.mark.parametrize(
    "where, name", [("flag", "gps"), ("flag", ""), ("scene", "gps"), ("campaign", "gps")]
)
def test_an_unknown_profile_is_one_line_exit_2_and_nothing_written(tmp_path, where, name):
    out = tmp_path / "out"
    table = f'[sensors]\nprofile = "{name}"\n'
    scene = str(_scene(tmp_path, table)) if where == "scene" else "paper"
    flag = ["--sensors", name] if where != "scene" else []
    args = ["--scene", scene, "--out", str(out), *flag]
    if where == "campaign":
        args = ["campaign", *args, "--runs", "1", "--workers", "1"]
    code, stdout, stderr = _validate(*args)
    assert code == 2 and stdout == ""
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    assert repr(name) in stderr and all(p in stderr for p in SENSOR_PROFILES), stderr
    assert ("--sensors" in stderr) == (where != "scene"), stderr
    assert not out.exists()


# ------------------------------------------------------------------ a flight on sensors: report, summary, recording
@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory):
    """validate --scene paper on its own sensors (rtk) and on --sensors ideal, with recordings."""
    runs = {}
    for name, extra in (("rtk", []), ("ideal", ["--sensors", "ideal"])):
        d = tmp_path_factory.mktemp(name)
        code, stdout, _ = _validate("--scene", "paper", "--out", str(d), *extra)
        runs[name] = code, stdout, json.loads((d / "report.json").read_text()), d / "paper.rrd"
    return runs


def test_the_report_carries_the_profile_and_the_navigation(paper_runs):
    code, _, report, _ = paper_runs["rtk"]
    assert code == 0, [c["id"] for c in report["checks"] if not c["passed"]]
    assert report["sensors"] == json.loads(json.dumps(sensor_profile("rtk").report()))
    nav = report["flight"]["navigation"]
    assert set(nav) == NAV_KEYS
    assert isinstance(nav["consistent"], bool)
    lo, hi = nav["nees_bounds"]
    assert 0 < lo < hi and 0 <= nav["nees_in_bounds_frac"] <= 1
    assert len(nav["beyond_3sigma_frac"]) == 3 and all(
        0 <= v <= 1 for v in nav["beyond_3sigma_frac"]
    )
    assert (
        0
        < nav["rms_position_error_m"]
        <= max(nav["max_horizontal_error_m"], nav["max_vertical_error_m"]) * np.sqrt(2)
    )


def test_the_summary_names_the_profile_and_the_navigation_error(paper_runs):
    _, stdout, report, _ = paper_runs["rtk"]
    nav = report["flight"]["navigation"]
    assert "sensors    rtk: " in stdout and "(the scene's)" in stdout
    line = next(ln for ln in stdout.splitlines() if ln.startswith("navigation "))
    assert line.startswith("navigation rtk sensors: position error ")
    assert f"{nav['rms_position_error_m']:.3g} m RMS" in line
    assert f"up to {nav['max_horizontal_error_m']:.3g} m" in line
    assert "filter NEES" in stdout and "within its 95 % bounds" in stdout


def test_the_recording_holds_the_estimate_and_the_error_within_its_band(paper_runs):
    _, _, report, rrd = paper_runs["rtk"]
    by = _entities(rrd)
    assert "/flight/estimate" in by and "/flight/estimate/uncertainty" in by
    enu = ("east", "north", "up")
    series = {
        (q, axis, part): _scalars(by[f"/navigation/{q}/{axis}/{part}"])
        for q in ("position", "velocity", "attitude")
        for axis in enu
        for part in ("error", "plus_3sigma", "minus_3sigma")
    }
    n = len(series["position", "east", "error"])
    assert n > 1000 and all(len(v) == n for v in series.values())
    for q in ("position", "velocity", "attitude"):
        for axis in enu:
            err, hi, lo = (series[q, axis, p] for p in ("error", "plus_3sigma", "minus_3sigma"))
            assert np.all(hi > 0) and np.array_equal(lo, -hi), (q, axis)
            if q == "position":  # a consistent filter: the true error inside its 3σ band
                assert np.mean(np.abs(err) <= hi) >= 0.95, axis
    nees, lower, upper = (
        _scalars(by[f"/navigation/nees/{p}"]) for p in ("value", "lower", "upper")
    )
    assert len(nees) == n and np.all(nees >= 0)
    assert [lower[0], upper[0]] == pytest.approx(report["flight"]["navigation"]["nees_bounds"])
    e = np.column_stack([series["position", a, "error"] for a in enu])
    att = np.column_stack([series["attitude", a, "error"] for a in enu])
    nav = report["flight"]["navigation"]
    assert np.linalg.norm(att, axis=1).max() == pytest.approx(nav["max_attitude_error_deg"])
    assert np.abs(e[:, 2]).max() == pytest.approx(nav["max_vertical_error_m"], rel=1e-6)
    assert np.hypot(e[:, 0], e[:, 1]).max() == pytest.approx(
        nav["max_horizontal_error_m"], rel=1e-6
    )


def test_ideal_sensors_fly_the_true_state_and_say_so(paper_runs):
    code, stdout, report, rrd = paper_runs["ideal"]
    assert code == 0
    assert report["sensors"] == json.loads(json.dumps(sensor_profile("ideal").report()))
    assert report["flight"]["navigation"] is None
    assert "sensors    ideal: the true state" in stdout and "the scene's: rtk" in stdout
    assert "navigation ideal sensors: the controller flew on the true state" in stdout
    assert not [e for e in _entities(rrd) if e.startswith("/navigation") or "estimate" in e]


def test_judge_on_ideal_sensors_is_the_flight_without_sensors():
    scene = load_scene("paper")
    p = plan(scene, "psoba", rng=1)
    o = judge(scene, p, 1, sensors="ideal")
    assert o.sensors.name == "ideal"
    from flightsim.parts import default_controller, make_vehicle

    craft = make_vehicle(scene)
    ref = flight_reference(flight_path(scene, p), SpeedLimits(scene.mission.cruise_speed_mps))
    bare = fly(craft, default_controller(craft), ref, scene, seed=1)
    assert np.array_equal(o.log.pos, bare.pos) and np.array_equal(o.log.esc, bare.esc)
    assert np.array_equal(o.log.est_pos, o.log.pos)


# ------------------------------------------------------------------ campaigns
def test_a_campaign_passes_its_sensors_to_every_flight(monkeypatch):
    from validation import pipeline
    from validation.campaign.run import CampaignSpec, run_one

    spec = CampaignSpec("paper", ("ba",), runs=2, pop=10, iterations=2, nodes=8, sensors="ideal")
    tasks = spec.tasks()
    assert [t["sensors"] for t in tasks] == ["ideal", "ideal"]
    seen = []

    def spy(*args, sensors=None, **kwargs):
        seen.append(sensors)
        raise RuntimeError("judged")

    monkeypatch.setattr(pipeline, "judge", spy)
    row = run_one(tasks[0])
    assert seen == ["ideal"] and row["status"] == "failed" and "judged" in row["error"]


def test_goal_allows_the_navigations_own_3_sigma_and_no_more():
    from types import SimpleNamespace

    import numpy as np

    from validation.flown import goal_allowance

    sig = np.array([[np.nan] * 3, [0.5, 0.5, 0.2], [0.4, 0.3, 0.0]])
    allowed, nav_3s = goal_allowance(SimpleNamespace(est_sigma_pos=sig), 2.0)
    assert nav_3s == pytest.approx(3.0 * 0.5)  # the last finite sample: |(0.4, 0.3, 0)| = 0.5
    assert allowed == pytest.approx(2.0 + 1.5)
    # on the true state (σ NaN throughout) only the goal's tolerance
    truth = SimpleNamespace(est_sigma_pos=np.full((4, 3), np.nan))
    assert goal_allowance(truth, 2.0) == (2.0, 0.0)


def test_below_a_goal_in_the_air_only_the_vertical_3_sigma_is_allowed(write_scene):
    """A GNSS's horizontal error does not put the vehicle lower: under an 11 m goal the
    requirement drops by the tolerance and the vertical 3σ, not by the whole 3-D allowance
    (which let a vehicle standing on the ground under the goal pass)."""
    from types import SimpleNamespace

    import numpy as np

    from flightsim.vehicle import Quadcopter
    from psoba.scene import load_scene
    from validation.flown import flown_required_clearance, goal_allowance, goal_allowance_down

    log = SimpleNamespace(est_sigma_pos=np.array([[1.96, 1.96, 0.97]]))
    allowed, _ = goal_allowance(log, 2.0)
    down = goal_allowance_down(log, 2.0)
    assert allowed == pytest.approx(2.0 + 3.0 * np.linalg.norm([1.96, 1.96, 0.97]))  # 10.8 m
    assert down == pytest.approx(2.0 + 3.0 * 0.97)  # 4.9 m
    assert goal_allowance_down(SimpleNamespace(est_sigma_pos=np.full((2, 3), np.nan)), 2.0) == 2.0
    scene = load_scene(
        write_scene(
            "[terrain]\nextent = [400.0, 200.0]\ncell = 10.0\nbase = 0.0\n"
            "[mission]\nstart = [50.0, 100.0, 0.0]\ngoal = [350.0, 100.0, 8.0]\n"
            "[airspace]\nmin_clearance = 10.0\n"
        )
    )
    fp = Quadcopter.footprint
    under = np.array([[350.0, 100.0, 1.0]])  # 7 m straight under the goal
    req = flown_required_clearance(scene, under, 5.0, fp, allowed, down)[0]
    hover = 8.0 - fp.gear_drop_m  # the footprint's clearance hovering at the goal
    assert req == pytest.approx(hover - down) and req > 2.5  # a vehicle 1 m up is too low
    # the whole 3-D allowance downwards would ask for less than nothing: the ground itself passes
    assert (
        flown_required_clearance(scene, under, 5.0, fp, allowed)[0]
        == pytest.approx(hover - allowed)
        and hover - allowed < 0.0
    )
