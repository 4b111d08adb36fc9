"""Hostile input, run as a user runs it: a real ``validate`` process for every case.

Sizes and rates out of their ranges end in one line and exit 2 before anything is written (no
report, no recording, no staging folder left in --out); a mission too short for 50 nodes is
planned with the most that fit, or refused with that number; a flight that ends early names its
cause first, and the checks it cut short say so instead of failing on their own.
"""

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = (ROOT / "psoba" / "scenes" / "paper.toml").read_text()

FLAT = """
name = "{name}"
[terrain]
extent = [{width}, 100.0]
cell = {cell}
[mission]
start = [10.0, 50.0, 0.0]
goal = [{goal_x}, 50.0, 5.0]
cruise_speed = {cruise}
"""
# 45 m from start to goal: 50 nodes would leave segments of 0.75 m, under the 1 m of Eq. 7
# The default 0.5 m clearance is the paper's, flown as paper flies it: on RTK navigation.
SHORT = FLAT.format(name="short", width=80.0, cell=1.0, goal_x=55.0, cruise=3.0)
SHORT += '[sensors]\nprofile = "rtk"\n'
# a no-fly zone across the line: the straight line takes 3400 s at 0.5 m/s, the detour more
DETOUR = """
name = "detour"
[terrain]
extent = [1800.0, 1000.0]
cell = 20.0
[mission]
start = [50.0, 500.0, 20.0]
goal = [1750.0, 500.0, 20.0]
cruise_speed = 0.5
[[no_fly]]
center = [900.0, 500.0]
radius = 300.0
"""
QUICK = ["--pop", "20", "--iterations", "5"]


def validate(args, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "validation.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
    )


def scene_file(tmp_path: Path, text: str, name: str = "scene.toml") -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def paper_with(old: str, new: str) -> str:
    assert old in PAPER, f"test bug: {old!r} not in the paper scene"
    return PAPER.replace(old, new, 1)


# (case, class, argv after the scene (SCENE: a file of the given text), text, key words)
REFUSED = [
    (
        "74.5 GiB of nodes",
        1,
        ["--scene", "paper", "--nodes", "100000"],
        None,
        ["n = 100000", "from 2 to 1000"],
    ),
    (
        "a MemoryError of bats",
        1,
        ["--scene", "paper", "--pop", "1000000"],
        None,
        ["population", "from 4 to 10000"],
    ),
    (
        "a cruise that flies for ever",
        1,
        ["--scene", "SCENE"],
        paper_with("cruise_speed = 5.0 ", "cruise_speed = 0.001"),
        ["mission.cruise_speed", "0.001", "[0.5, 30] m/s"],
    ),
    (
        "a peak that overflows the cost",
        1,
        ["--scene", "SCENE"],
        paper_with("height = 30.0", "height = 1e308"),
        ["terrain.peaks[0].height", "[-9500, 9500] m"],
    ),
    (
        "population × samples beyond memory",
        1,
        ["--scene", "paper", "--pop", "5000"],
        None,
        ["GiB of working memory", "2 GiB"],
    ),
    (
        "a search of days",
        1,
        ["--scene", "paper", "--pop", "1000", "--iterations", "5000"],
        None,
        ["5,000,000 path evaluations", "1,000,000"],
    ),
    (
        "a seed beyond 32 bits",
        1,
        ["--scene", "paper", "--seed", str(2**40)],
        None,
        ["--seed", "4294967295"],
    ),
    (
        "a hurricane and a half",
        1,
        ["--scene", "paper", "--wind", "steady=100,0"],
        None,
        ["--wind", "[-60, 60]"],
    ),
    (
        "a gust after the end of time",
        1,
        ["--scene", "paper", "--wind", "gust=1e12,5,1,0"],
        None,
        ["gust 1 start", "[0, 3600]"],
    ),
    (
        "a ceiling in space",
        1,
        ["--scene", "SCENE"],
        paper_with("ceiling_agl = 60.0", "ceiling_agl = 1e7"),
        ["airspace.ceiling_agl", "(0, 10000] m"],
    ),
    (
        "a straight line of hours",
        1,
        ["--scene", "SCENE"],
        FLAT.format(name="far", width=4000.0, cell=10.0, goal_x=3900.0, cruise=0.5),
        ["mission.cruise_speed", "7781 s", "3600 s a flight may last"],
    ),
    (
        "a planned route of hours",
        1,
        ["--scene", "SCENE", *QUICK],
        DETOUR,
        ["the flight would take", "3600 s a flight may last", "cruise_speed"],
    ),
    (
        "50 nodes asked on a 45 m mission",
        7,
        ["--scene", "SCENE", "--nodes", "50"],
        SHORT,
        ["50 nodes are too many", "0.75 m", "give at most 37 nodes"],
    ),
    (
        "a mission too short for any nodes",
        7,
        ["--scene", "SCENE"],
        FLAT.format(name="tiny", width=20.0, cell=1.0, goal_x=12.0, cruise=3.0),
        ["too short to plan", "even 2 nodes"],
    ),
]


@pytest.mark.parametrize(
    ("case", "cls", "argv", "text", "words"), REFUSED, ids=[r[0] for r in REFUSED]
)
def test_refused_in_one_line_before_anything_is_written(tmp_path, case, cls, argv, text, words):
    argv = [scene_file(tmp_path, text) if a == "SCENE" else a for a in argv]
    out = tmp_path / "out"
    proc = validate([*argv, "--out", str(out), "--no-recording"], tmp_path)
    assert proc.returncode == 2, (case, proc.returncode, proc.stderr[-2000:])
    err = proc.stderr
    assert err.startswith("validate: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    left = sorted(p.name for p in out.iterdir()) if out.exists() else []
    assert left == [], f"{case}: left in --out: {left}"
    assert proc.stdout.count("verdict") == 0


def test_too_many_runs_for_a_campaign_is_refused(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "validation.cli", "campaign", "--scene", "paper"]
        + ["--runs", "100000", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr and "at most 10000" in proc.stderr
    assert not out.exists()


# ------------------------------------------------------------------ class 7: causes a user can act on
def test_a_short_mission_is_planned_with_the_nodes_that_fit(tmp_path):
    out = tmp_path / "out"
    proc = validate(["--scene", scene_file(tmp_path, SHORT), "--out", str(out)], tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "37 nodes, not the paper's 50" in proc.stdout and proc.stderr == ""
    assert not list(out.glob(".validate-*"))
    report = json.loads((out / "report.json").read_text())
    assert report["plan"]["nodes"] == 37 and "45.0 m apart" in report["plan"]["nodes_note"]
    seg = next(c for c in report["checks"] if c["id"] == "min_segment_length")
    assert seg["passed"] and seg["value"] >= 1.0
    assert report["flight"]["reached_goal"] and report["verdict"] == "flyable"


def test_a_loss_of_control_in_a_gale_names_its_cause_first(tmp_path):
    out = tmp_path / "out"
    proc = validate(
        ["--scene", "paper", "--pop", "20", "--iterations", "10", "--wind", "steady=30,0"]
        + ["--constraints", "soft"]  # the plan this gale was chosen for
        + ["--out", str(out), "--no-recording"],
        tmp_path,
    )
    assert proc.returncode == 1 and proc.stderr == ""
    assert not list(out.glob(".validate-*"))
    lines = proc.stdout.splitlines()
    flight = next(line for line in lines if line.startswith("flight "))
    verdict = next(line for line in lines if line.startswith("verdict "))
    # The gale tips the vehicle over on its pad or takes control from it in the air: either way
    # the cause, in words with the wind, comes first, never "the state became NaN".
    causes = ("lost control", "fell out of control", "crashed into the terrain")
    cause = next((c for c in causes if f"{c} in a 30 m/s wind from the west" in flight), None)
    assert cause is not None and "NaN" not in flight.split("(")[0], flight
    assert verdict.startswith(f"verdict    UNFLYABLE: {cause} in a 30 m/s wind")
    report = json.loads((out / "report.json").read_text())
    assert report["flight"]["cause"].startswith(f"{cause} in a 30 m/s wind from the west")
    assert report["flight"]["message"] in report["flight"]["cause"]  # how it ended, after the cause
    flown = report["checks"][
        [c["id"] for c in report["checks"]].index("crash_or_loss_of_control") :
    ]
    assert flown[0]["id"] == "crash_or_loss_of_control" and not flown[0]["passed"]
    failed = [c for c in flown[1:] if not c["passed"]]
    cut = [c["id"] for c in failed if "cut_short_at_s" in c["extra"]]
    assert "goal_reached" in cut
    if (
        report["flight"]["exit_status"] == "diverged"
    ):  # a flight that diverged: "no NaN" fails with the end, cut short by it
        assert "flight_finite" in cut
    # the run-up to the end is the cause's doing; what fails on its own is the wind itself,
    # over the F450's limit, and the flown limits the gale broke before that run-up began
    own = [c["id"] for c in failed if c["id"] not in cut]
    assert "mean_wind" in own
    assert set(own) <= {"mean_wind", "flown_tilt", "body_rates", "flown_terrain_clearance"}, own
    wind = next(c for c in failed if c["id"] == "mean_wind")
    assert wind["value"] > wind["limit"] == report["vehicle"]["limits"]["max_wind_mps"]
    failed = [c for c in failed if c["id"] in cut]
    assert sorted(report["flight"]["cut_short_checks"]) == sorted(cut)
    assert all("cut short from t = " in c["detail"] for c in failed)
    assert all(f"{cause} in a 30 m/s wind" in c["detail"] for c in failed)
    table = [line for line in lines if line.startswith("  cut ")]
    assert len(table) == len(cut)


def test_the_built_in_scenes_keep_the_papers_50_nodes():
    from psoba.planner import PlanParams, node_count
    from psoba.scene import load_scene

    for name in ("paper", "real_dem"):
        assert node_count(load_scene(name), PlanParams()) == (50, "")


def test_the_shortest_segment_bound_holds_for_every_path(tmp_path):
    """No path on the planes has a manoeuvre segment shorter than shortest_segment_m."""
    from psoba.cost import CostModel, segment_lengths
    from psoba.encoding import Encoding
    from psoba.planner import shortest_segment_m
    from psoba.scene import load_scene

    sc = load_scene(scene_file(tmp_path, SHORT))
    rng = np.random.default_rng(0)
    for n, smooth in ((37, True), (50, True), (20, False)):
        enc = Encoding(sc, n)
        paths = enc.decode(rng.random((200, enc.dim)))
        mp = CostModel(sc, n, smooth=smooth).manoeuvre_points(paths)
        bound = shortest_segment_m(sc, n, smooth=smooth)
        assert segment_lengths(mp).min() >= bound - 1e-9
        straight = CostModel(sc, n, smooth=smooth).manoeuvre_points(enc.straight()[None])
        horizontal = np.linalg.norm(np.diff(straight[0, :, :2], axis=0), axis=1)
        assert horizontal.min() == pytest.approx(bound, rel=1e-9)  # and it is reached


def test_the_final_excursion_is_the_stretch_outside_the_limits_that_runs_into_the_end():
    from validation.flown import RECOVERY_S, _final_excursion

    t = np.arange(0.0, 20.0, 0.5)
    ok = np.ones(len(t), dtype=bool)
    assert _final_excursion(t, ok) == len(t)  # within its limits to the end: no excursion
    ok[4:6] = False  # 2–2.5 s, then 7 s within every limit: recovered
    ok[20:] = False  # from 10 s to the end
    assert _final_excursion(t, ok) == 20
    ok[20 + 3] = True  # back within for less than RECOVERY_S: the same excursion
    assert RECOVERY_S > 0.5 and _final_excursion(t, ok) == 20
    ok[:] = True
    ok[10] = False  # out at 5 s only, then within for 14.5 s before the end: not the run-up
    assert _final_excursion(t, ok) == len(t)


@pytest.mark.parametrize(
    ("limit", "words"),
    [
        ("max_tilt_deg = 500.0", ["limit max_tilt_deg = 500.0", "[0, 90]"]),
        ("flown_clearance_frac = 3.0", ["limit flown_clearance_frac = 3.0", "[0, 1]"]),
    ],
)
def test_a_gates_limit_out_of_its_range_is_refused_before_planning(tmp_path, limit, words):
    gates = tmp_path / "gates.toml"
    gates.write_text(f"[limits]\n{limit}\n")
    out = tmp_path / "out"
    proc = validate(["--scene", "paper", "--gates", str(gates), "--out", str(out)], tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    for w in words:
        assert w in proc.stderr, (w, proc.stderr)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("file", "text", "key"),
    [
        ("gates.toml", '[gates]\n"plan.length_m" = { max = 1%s }\n', 'gates."plan.length_m".max'),
        ("gates.toml", "[limits]\nmax_tilt_deg = 1%s\n", "limits.max_tilt_deg"),
        ("scene.toml", PAPER.replace("cruise_speed = ", "cruise_speed = 1%s #"), "cruise_speed"),
    ],
)
def test_an_integer_beyond_tomls_range_is_one_line(tmp_path, file, text, key):
    # tomllib reads any integer; one beyond a float once overflowed math.isfinite (a traceback)
    path = tmp_path / file
    path.write_text(text % ("0" * 400))
    argv = (
        ["--scene", str(path)]
        if file == "scene.toml"
        else ["--scene", "paper", "--gates", str(path)]
    )
    proc = validate([*argv, "--out", str(tmp_path / "out")], tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert key in proc.stderr and "64-bit" in proc.stderr, proc.stderr


def test_a_number_a_float_cannot_hold_is_no_number():
    from psoba.errors import InputError, is_number, require_in

    assert not is_number(10**400) and is_number(2**63)
    with pytest.raises(InputError, match=r"x = 1000.*… must be a finite number"):
        require_in(10**400, "x")


# ------------------------------------------------------------ hostile GIS files, DEMs and scenes
def strict_read(path, kind="building", **opts):
    """read_prisms on real_dem's terrain, with every warning an error: one InputError or nothing."""
    import warnings

    from psoba.gis import read_prisms

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read_prisms(path, jacksboro_terrain(), kind, **opts)


def jacksboro_terrain():
    from psoba.scene import load_scene

    if not hasattr(jacksboro_terrain, "t"):
        jacksboro_terrain.t = load_scene("real_dem").terrain
    return jacksboro_terrain.t


def ring_lonlat(xy):
    from psoba.dem import local_to_lonlat

    return [[float(a), float(b)] for a, b in local_to_lonlat(jacksboro_terrain(), np.array(xy))]


SQUARE_M = [(4000.0, 2000.0), (4100.0, 2000.0), (4100.0, 2100.0), (4000.0, 2100.0)]


def geojson(tmp_path, rings, **props) -> Path:
    path = tmp_path / "x.geojson"
    feats = [
        {
            "type": "Feature",
            "properties": props,
            "geometry": {"type": "Polygon", "coordinates": [r]},
        }
        for r in rings
    ]
    # json writes NaN as NaN, which GDAL's GeoJSON reader takes
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


def test_a_gis_ring_that_is_not_a_polygon_is_refused_naming_the_feature(tmp_path):
    from psoba.errors import InputError

    good = ring_lonlat(SQUARE_M)
    nan = [[float("nan"), good[0][1]], *good[1:], [float("nan"), good[0][1]]]
    mid_nan = [good[0], [float("nan"), good[1][1]], *good[2:], good[0]]
    for ring in (good, nan, mid_nan, [good[0]] * 4):  # not closed, NaN corners, one point
        path = geojson(tmp_path, [[*ring_lonlat(SQUARE_M[:1]), *ring_lonlat(SQUARE_M[:1])], ring])
        with pytest.raises(
            InputError, match=r"x\.geojson: feature \d is not a valid polygon \("
        ) as e:
            strict_read(path, height=5.0)
        assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    ("kind", "props", "words"),
    [
        ("building", {"height": 1e30}, "height = 1e+30 is outside [0.1, 1000] m"),
        ("building", {"height": 1001.0}, "height = 1001.0 is outside [0.1, 1000] m"),
        ("building", {"height": True}, "height = True is a boolean, not a number"),
        ("building", {"height": -5.0}, "height = -5.0 is outside [0.1, 1000] m"),
        ("no_fly", {"floor": 1e300, "ceiling": 1e301}, "floor = 1e+300 is outside [0, 10000] m"),
        ("no_fly", {"ceiling": 1e301}, "ceiling = 1e+301 is outside [0.1, 10000] m"),
        ("no_fly", {"floor": False}, "floor = False is a boolean"),
    ],
)
def test_gis_attributes_keep_the_toml_keys_ranges(tmp_path, kind, props, words):
    from psoba.errors import InputError

    path = geojson(tmp_path, [[*ring_lonlat(SQUARE_M), ring_lonlat(SQUARE_M)[0]]], **props)
    keys = {"height_key": "height"} if kind == "building" else {}
    keys |= {f"{k}_key": k for k in props if k != "height"}
    with pytest.raises(InputError) as e:
        strict_read(path, kind, **keys)
    assert "feature 0" in str(e.value) and words in str(e.value), str(e.value)


def test_gis_coordinates_out_of_any_crs_are_refused_without_warnings(tmp_path):
    from psoba.errors import InputError

    ring = ring_lonlat(SQUARE_M)
    ring = [[1e300, 1e300], *ring[1:], [1e300, 1e300]]
    with pytest.raises(InputError, match=r"feature 0 is not a valid polygon \(a corner at"):
        strict_read(geojson(tmp_path, [ring]), height=5.0)


def test_an_empty_feature_collection_holds_no_polygons(tmp_path):
    from psoba.errors import InputError

    path = tmp_path / "x.geojson"
    path.write_text('{"type": "FeatureCollection", "features": []}')
    with pytest.raises(InputError, match=r"x\.geojson: holds no polygons \(no features at all\)"):
        strict_read(path)


NPZ_SCENE = """
name = "npz"
[terrain]
dem = "dem.npz"
[mission]
start = [50.0, 50.0, 5.0]
goal = [300.0, 300.0, 10.0]
"""


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (
            {"cell_m": np.array([10.0, 10.0])},
            "'cell_m' = an array of shape (2,) must be one positive",
        ),
        ({"cell_m": "ten"}, "'cell_m' = 'ten' must be one positive number"),
        ({"cell_m": True}, "'cell_m' = True must be one positive number"),
        (
            {"cell_m": 10.0, "crs": "EPSG:999999"},
            "'crs' = 'EPSG:999999' is not a coordinate system",
        ),
        ({"cell_m": 10.0, "crs": "hello"}, "'crs' = 'hello' is not a coordinate system"),
        ({"cell_m": 1e6}, "its terrain is 5.9e+07 m × 4.9e+07 m, outside [1, 50000] m a side"),
        ({"cell_m": 1e-6}, "outside [1, 50000] m a side"),
    ],
)
def test_a_bad_npz_dem_is_one_line(tmp_path, extra, words):
    from psoba.errors import InputError
    from psoba.scene import load_scene

    np.savez(tmp_path / "dem.npz", elevation=np.full((50, 60), 100.0), **extra)
    (tmp_path / "s.toml").write_text(NPZ_SCENE)
    with pytest.raises(InputError) as e:
        load_scene(tmp_path / "s.toml")
    assert "dem.npz" in str(e.value) and words in str(e.value), str(e.value)


def test_an_unknown_npz_crs_at_the_command_line_is_one_line(tmp_path):
    np.savez(
        tmp_path / "dem.npz", elevation=np.full((50, 60), 100.0), cell_m=10.0, crs="EPSG:999999"
    )
    proc = validate(["--scene", scene_file(tmp_path, NPZ_SCENE), "--describe"], tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("validate: error: ") and "'crs' = 'EPSG:999999'" in proc.stderr


SLOPE = """
name = "slope"
[terrain]
extent = [200.0, 200.0]
[[terrain.peaks]]
center = [20.0, 120.0]
height = {height}
spread = [1000.0, 120.0]
[mission]
start = [20.0, 20.0, {start_agl}]
goal = [180.0, 170.0, {goal_agl}]
cruise_speed = 5.0
[airspace]
ceiling_agl = 60.0
min_clearance = 2.0
"""


def test_a_start_or_goal_on_ground_too_steep_to_stand_on_is_refused(tmp_path):
    from psoba.errors import SceneError
    from psoba.scene import load_scene
    from psoba.scene_ranges import MAX_STANDING_SLOPE_DEG

    def scene(**kw):
        (tmp_path / "s.toml").write_text(SLOPE.format(**kw))
        return tmp_path / "s.toml"

    # the start's ground slopes 46°, then 35°: both steeper than a vehicle may lean
    for height, degrees in ((150.0, "46.2°"), (100.0, "34.")):
        with pytest.raises(
            SceneError, match=r"mission\.start: the ground at \(20\.0, 20\.0\) slopes"
        ) as e:
            load_scene(scene(height=height, start_agl=0.0, goal_agl=10.0))
        assert degrees in str(e.value) and f"{MAX_STANDING_SLOPE_DEG:g}°" in str(e.value)
    # the same start 1 m up, off the ground, and gentler ground are fine
    load_scene(scene(height=150.0, start_agl=1.0, goal_agl=10.0))
    s = load_scene(scene(height=40.0, start_agl=0.0, goal_agl=10.0))
    assert math.degrees(float(s.terrain.slope(np.array(s.mission.start_m[:2])))) < 30.0
    # a goal on the ground is a landing there: the same rule
    with pytest.raises(SceneError, match=r"mission\.goal: the ground at"):
        load_scene(scene(height=-150.0, start_agl=5.0, goal_agl=0.0))


def test_wind_errors_name_the_file_once_and_a_byte_order_mark_is_read(tmp_path):
    from psoba.errors import SceneError
    from psoba.scene import load_scene

    text = FLAT.format(name="w", width=80.0, cell=1.0, goal_x=55.0, cruise=3.0)
    path = tmp_path / "w.toml"
    path.write_text(text + "[wind]\nsteady = [100.0, 0.0, 0.0]\n")
    with pytest.raises(SceneError) as e:
        load_scene(path)
    assert str(e.value).count("w.toml") == 1 and "wind.steady: east 100 is outside" in str(e.value)
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert load_scene(path).name == "w"


def test_an_empty_gis_file_name_is_refused_as_empty(tmp_path):
    from psoba.errors import SceneError
    from psoba.scene import load_scene

    text = (ROOT / "psoba" / "scenes" / "real_dem.toml").read_text()
    for f in (ROOT / "psoba" / "scenes").glob("real_dem_*.geojson"):
        (tmp_path / f.name).write_text(f.read_text())
    (tmp_path / "geo.toml").write_text(text + '\n[[buildings]]\nfile = ""\n')
    with pytest.raises(SceneError, match=r"buildings\[\d\]\.file: is empty; give the path of a"):
        load_scene(tmp_path / "geo.toml")


LEG = FLAT.format(name="leg", width=400.0, cell=5.0, goal_x=390.0, cruise=5.0) + (
    "[airspace]\nmin_clearance = 10.0\n[[threats]]\ncenter = [15.0, 50.0, {z}]\nradius = 6.0\n"
)


@pytest.mark.parametrize(("z", "refused"), [(5.0, True), (18.0, False)])
def test_a_threat_across_the_take_off_leg_is_refused_as_no_plan_can_avoid_it(tmp_path, z, refused):
    # the pad (10, 50, 0) and its take-off point 10 m up are both 7.1 m from a threat 5 m beside
    # and 5 m above the pad, radius 6: only the vertical leg between them passes through it
    from psoba.errors import SceneError
    from psoba.scene import load_scene

    path = scene_file(tmp_path, LEG.format(z=z))
    if not refused:  # the same threat above the take-off point: the planner's to avoid
        assert load_scene(path).threats
        return
    with pytest.raises(
        SceneError, match=r"take-off leg.*between 0 and 10 m.*threat radius from 1\.\d to 8\.\d m"
    ):
        load_scene(path)


@pytest.mark.parametrize(
    ("table", "centre"),
    [("no_fly", "[5000.0, 50.0]"), ("threats", "[5000.0, 50.0, 10.0]")],
)
def test_a_zone_or_threat_wholly_off_the_terrain_is_refused(tmp_path, table, centre):
    # a mistyped centre once silently dropped the restriction (a building's was refused)
    from psoba.errors import SceneError
    from psoba.scene import load_scene

    body = FLAT.format(name="off", width=400.0, cell=5.0, goal_x=390.0, cruise=5.0)
    ok = body + f"[[{table}]]\ncenter = {centre.replace('5000.0', '410.0')}\nradius = 20.0\n"
    assert load_scene(scene_file(tmp_path, ok, "ok.toml"))  # 10 m off, its radius reaches in
    off = body + f"[[{table}]]\ncenter = {centre}\nradius = 20.0\n"
    with pytest.raises(SceneError, match=rf"{table}\[0\].center: .* does not reach the terrain"):
        load_scene(scene_file(tmp_path, off))
