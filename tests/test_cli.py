"""The validate command: the scene summary, and one-line errors with exit status 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from validation.cli import main


def test_real_dem_summary(capsys):
    assert main(["--scene", "real_dem", "--describe"]) == 0
    out = capsys.readouterr().out
    assert "builtin:jacksboro" in out
    # the 7 × 6 km window, covered by the DEM's cell centres (within a cell beyond each edge)
    assert "7.09 km × 6.10 km" in out
    assert "under the terrain" in out and "ceiling 120 m above ground" in out


def test_quiet_prints_nothing(capsys, tmp_path):
    argv = [
        "--scene",
        "paper",
        "--quiet",
        "--pop",
        "10",
        "--iterations",
        "3",
        "--nodes",
        "8",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) in (0, 1)
    assert capsys.readouterr().out == ""
    assert (tmp_path / "report.json").exists()


def test_an_impossible_plan_exits_1(write_scene, capsys, tmp_path):
    wall = write_scene(replace={"size = [10.0, 20.0, 15.0]": "size = [10.0, 300.0, 500.0]"})
    argv = [
        "--scene",
        str(wall),
        "--pop",
        "10",
        "--iterations",
        "3",
        "--nodes",
        "8",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "NOT feasible" in out and "verdict    UNFLYABLE" in out


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--scene", "moon"], "unknown scene 'moon'"),
        ([], "--scene"),
        (["--scene", "paper", "--bogus"], "unrecognized arguments: --bogus"),
        (["--scene", "/nonexistent/scene.toml"], "scene file not found"),
        (["--scene", "paper", "--pop", "3"], "at least 4"),
        (["--scene", "paper", "--iterations", "0"], "iterations = 0"),
        (["--scene", "paper", "--nodes", "1"], "n = 1"),
        (["--scene", "paper", "--seed", "-4"], "negative"),
        (["--scene", "paper", "--algorithm", "ga"], "invalid choice: 'ga'"),
        (["--scene", "paper", "--pop", "many"], "invalid int value"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and err.startswith("validate: error: ")


def test_bad_dem_scene_as_a_process_has_no_traceback(write_scene, tmp_path):
    (tmp_path / "broken.tif").write_bytes(b"II*\x00garbage")
    path = write_scene(
        """
        name = "b"
        [terrain]
        dem = "broken.tif"
        [mission]
        start = [0, 0, 1]
        goal = [10, 10, 1]
        """
    )
    proc = subprocess.run(
        [sys.executable, "-m", "validation.cli", "--scene", str(path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
    assert "broken.tif" in proc.stderr


# ------------------------------------------------------------------ the registry and the weather
def test_algorithm_choices_come_from_the_registry():
    from psoba.optim import ALGORITHMS
    from validation.cli import _parser
    from validation.cli_campaign import campaign_parser

    (action,) = [a for a in _parser()._actions if a.dest == "algorithm"]
    assert list(action.choices) == list(ALGORITHMS)
    assert campaign_parser().get_default("algorithms") == ",".join(ALGORITHMS)


def test_an_unknown_algorithm_lists_the_registry(capsys):
    from psoba.optim import ALGORITHMS

    assert main(["--scene", "paper", "--algorithm", "ga"]) == 2
    err = capsys.readouterr().err
    assert "(choose from " + ", ".join(repr(a) for a in ALGORITHMS) + ")" in err


@pytest.mark.parametrize(
    ("wind", "words"),
    [
        ({}, "calm"),
        ({"steady_mps": (12.0, 0.0, 0.0)}, "12 m/s from the west"),
        ({"steady_mps": (0.0, -5.0, 0.0)}, "5 m/s from the north"),
        ({"steady_mps": (-3.0, -3.0, 0.0)}, "4.2 m/s from the northeast"),
        ({"steady_mps": (0.0, 0.0, 1.5)}, "1.5 m/s updraft"),
        ({"steady_mps": (2.0, 0.0, -0.5)}, "2 m/s from the west, 0.5 m/s downdraft"),
        (
            {"turbulence": 3, "turbulence_wind_mps": 15.0},
            "no steady wind, moderate turbulence (W20 15 m/s at 20 ft, σ_w 1.5 m/s; "
            "Milspec 3 only turns it on)",
        ),
        (
            {
                "steady_mps": (12.0, 0.0, 0.0),
                "turbulence": 4,
                "turbulence_wind_mps": 10.0,
                "gusts": ((60.0, 1.0, 2.0, 6.0, (0.0, -1.0, 0.0)),),
            },
            "12 m/s from the west, turbulence between light and moderate (W20 10 m/s at 20 ft, "
            "σ_w 1 m/s; Milspec 4 only turns it on), gust 6 m/s from the north at 60 s",
        ),
        (
            {"gusts": ((5.5, 1.0, 2.0, 3.0, (0.0, 0.0, 1.0)),)},
            "no steady wind, gust 3 m/s upward at 5.5 s",
        ),
    ],
)
def test_the_weather_in_words(wind, words):
    from psoba.scene import Gust, Wind
    from validation.weather_text import describe_wind

    gusts = tuple(Gust(*g) for g in wind.pop("gusts", ()))
    assert describe_wind(Wind(**wind, gusts=gusts)) == words


def test_compass_points_are_where_the_wind_blows_from():
    import math

    from validation.weather_text import COMPASS, compass_from

    assert COMPASS[::4] == ("north", "east", "south", "west") and len(COMPASS) == 16
    for k, point in enumerate(COMPASS):
        bearing = math.radians(22.5 * k)  # from; the air moves the other way
        assert compass_from(-math.sin(bearing), -math.cos(bearing)) == point
    assert compass_from(1.0, 0.1) == "west"  # 5.7° off: still the nearest point
    assert compass_from(1.0, 0.3) == "west-southwest"  # 16.7° off


def test_the_run_summary_says_the_wind_in_words(tmp_path, capsys):
    argv = ["--scene", "paper", "--pop", "10", "--iterations", "3", "--nodes", "8"]
    argv += ["--out", str(tmp_path), "--no-recording", "--wind", "steady=0,-4"]
    assert main(argv) in (0, 1)
    out = capsys.readouterr().out
    (flight,) = [line for line in out.splitlines() if line.startswith("flight ")]
    assert flight.endswith("wind: 4 m/s from the north") and "Wind(" not in out


# ------------------------------------------------------------------ names, streams, signals, workers
@pytest.mark.parametrize("name", ["paper", "real_dem", "run-2", "Höhenzug"])
def test_names_of_letters_digits_dashes_and_underscores_are_names(name):
    from validation.files import check_name

    check_name(name, "the scene name", "rename it")


@pytest.mark.parametrize("name", ["", ".", "..", "a b", "a/b", "a\\b", "a\nb", "tab\t", "x.y"])
def test_anything_else_cannot_name_output_files(name):
    from psoba.errors import InputError
    from validation.files import check_name

    with pytest.raises(InputError, match="cannot name output files") as exc:
        check_name(name, "the scene name", "rename it")
    assert "\n" not in str(exc.value) and "letters, digits, '-' and '_'" in str(exc.value)


def test_text_a_stream_cannot_encode_is_written_in_ascii():
    import io

    from validation.process import GuardedStream, to_ascii

    assert (
        to_ascii("≥ 0.5 m, 70°, 2 × 3, −4, Höhe, ψ…") == ">= 0.5 m, 70 deg, 2 x 3, -4, Hohe, psi..."
    )
    raw = io.BytesIO()
    stream = GuardedStream(io.TextIOWrapper(raw, encoding="cp1252", errors="strict"))
    stream.write("≤ 5°\n")  # cp1252 has the degree sign but not ≤
    stream.flush()
    assert raw.getvalue().decode("cp1252") == "<= 5°\n"


def test_a_stream_that_fails_ends_its_output_not_the_command():
    import errno

    from validation.process import GuardedStream

    class Full:
        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            raise OSError(errno.ENOSPC, "No space left on device")

    stream = GuardedStream(Full())
    assert stream.write("summary\n") == len("summary\n")
    stream.flush()
    assert stream.error.errno == errno.ENOSPC


def test_the_command_puts_the_signal_handlers_back(tmp_path):
    import signal

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    assert main(["--scene", "paper", "--describe", "--quiet"]) == 0
    assert {s: signal.getsignal(s) for s in before} == before


def test_workers_are_never_more_than_the_runs():
    from validation.campaign import worker_count

    assert worker_count(999, 1) == 1 and worker_count(None, 1) == 1 and worker_count(2, 10) == 2


def test_an_aborted_pool_stops_its_busy_workers_at_once():
    import concurrent.futures
    import time

    from validation.campaign.run import WorkerPool

    pool = WorkerPool(2)
    futures = [pool.submit(time.sleep, 600) for _ in range(3)]
    while not any(f.running() for f in futures):
        time.sleep(0.01)
    processes = list(pool._processes.values())
    assert pool.busy()
    pool.abort()
    assert all(not p.is_alive() for p in processes)
    # nothing waits for ever on a run of a stopped pool (the timeout is a safety net)
    done, _ = concurrent.futures.wait(futures, timeout=60)
    assert len(done) == 3


def test_the_summary_names_the_weather_flown_when_wind_replaces_the_scenes(tmp_path, capsys):
    code = main(
        [
            "--scene",
            "paper",
            "--wind",
            "steady=12,0",
            "--pop",
            "8",
            "--iterations",
            "2",
            "--no-recording",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    out = capsys.readouterr().out
    weather = next(line for line in out.splitlines() if line.startswith("weather"))
    assert code != 2 and (tmp_path / "run" / "report.json").exists()  # the run went through
    assert "12 m/s from the west (from --wind; the scene's: calm)" in weather


SMALL_RUN = [
    "--scene",
    "paper",
    "--pop",
    "10",
    "--iterations",
    "5",
    "--nodes",
    "8",
    "--replan",
    "0",
]


def _refused_before_planning(argv, capsys, monkeypatch, *fragments):
    """Exit 2 with one line holding ``fragments``, and no planning started."""
    from validation import cli

    def no_planning(*a, **k):
        raise AssertionError("the run was planned before its input was refused")

    monkeypatch.setattr(cli, "replan_run", no_planning)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in err, err


@pytest.mark.parametrize(
    "option", ["--baseline", "--gates", "--junit", "--vehicle", "--out", "--sensors", "--scene"]
)
def test_an_empty_value_is_refused_not_ignored(option, tmp_path, capsys, monkeypatch):
    argv = [*SMALL_RUN, "--out", str(tmp_path / "o"), option, ""]
    words = ("--sensors", "''", "unknown") if option == "--sensors" else ("empty value",)
    _refused_before_planning(argv, capsys, monkeypatch, option, *words)


def test_empty_values_are_refused_by_the_other_commands_too(tmp_path, capsys):
    for argv in (
        ["campaign", "--scene", "paper", "--out", ""],
        ["campaign", "--scene", "paper", "--gates", ""],
        ["compare", str(tmp_path), str(tmp_path), "--gates", ""],
        ["compare", "", str(tmp_path)],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "empty value" in err and err.count("\n") == 1, (argv, err)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--iterations", "2", "--evaluations", "300"], ("--evaluations", "--iterations")),
        (["--evaluations", "300", "--iterations", "2"], ("--iterations", "--evaluations")),
        (["campaign", "--scene", "paper", "--fly", "--no-fly"], ("--no-fly", "--fly")),
        (["campaign", "--scene", "paper", "--no-fly", "--fly"], ("--fly", "--no-fly")),
    ],
)
def test_alternatives_refuse_each_other(argv, words, tmp_path, capsys, monkeypatch):
    if argv[0] != "campaign":
        argv = [*SMALL_RUN, "--out", str(tmp_path / "o"), *argv]
    _refused_before_planning(argv, capsys, monkeypatch, "not allowed with", *words)


def test_a_repeated_fly_flag_is_no_conflict():
    from validation.cli_campaign import campaign_parser

    assert campaign_parser().parse_args(["--scene", "p", "--no-fly", "--no-fly"]).fly is False
    assert campaign_parser().parse_args(["--scene", "p"]).fly is True


def test_a_junit_file_that_cannot_be_written_is_refused_before_planning(
    tmp_path, capsys, monkeypatch
):
    # /proc lets root pass os.access, but no file can be made in it
    argv = [*SMALL_RUN, "--out", str(tmp_path / "o"), "--junit", "/proc/junit.xml"]
    _refused_before_planning(argv, capsys, monkeypatch, "--junit /proc/junit.xml", "give another")
    assert not list(Path("/proc").glob(".junit.xml.*"))


def test_a_rerun_leaves_no_output_of_an_earlier_run(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    earlier = {"format": 1, "scene": {"name": "other"}, "seed": 1}
    (out / "report.json").write_text(json.dumps(earlier))
    for name in ("paper.rrd", "other.rrd", "dossier.html", "mission.plan", "flight.kml"):
        (out / name).write_text("of the earlier run")
    (out / "notes.txt").write_text("the user's own")
    assert main([*SMALL_RUN, "--seed", "2", "--no-recording", "--quiet", "--out", str(out)]) in (
        0,
        1,
    )
    assert sorted(p.name for p in out.iterdir()) == ["flight.npz", "notes.txt", "report.json"]
    assert json.loads((out / "report.json").read_text())["seed"] == 2


def test_a_plan_over_its_manoeuvre_limits_is_not_called_plainly_feasible():
    # clear of every obstacle (feasible: it is flown and the checks judge it) but over a limit
    from types import SimpleNamespace

    from validation.cli_text import plan_summary

    terms = {"fuel": 1.0, "altitude": 0.1, "collision": 0.0, "manoeuvre": 0.5}
    p = SimpleNamespace(
        terms_smoothed=terms, algorithm="psoba", seed=1, params=SimpleNamespace(pop=10, n_nodes=8),
        iterations=5, nfev=60, plan_time_s=0.1, final_iteration=4, cost=1.6, length_m=2446.2,
        max_turn_deg=127.7, max_pitch_deg=32.6, feasible=True, manoeuvre_ok=False, message="m",
    )  # fmt: skip
    assert "feasible, over its manoeuvre limits: m" in plan_summary(p)
    assert "max turn 127.7°, max pitch 32.6°, feasible: m" in plan_summary(
        SimpleNamespace(**{**vars(p), "manoeuvre_ok": True})
    )


def test_the_summary_states_the_air_against_the_standard_atmosphere(write_scene):
    # a default 15 °C on a 4400 m plateau is ISA+29 K: it drives the barometer and the pack
    from psoba.scene import load_scene
    from validation.cli_text import air_text, air_warning

    low = load_scene(write_scene())
    assert "ISA+" in air_text(low) or "ISA-" in air_text(low)
    high = load_scene(write_scene(replace={"base = 50.0": "base = 4400.0"}, name="high.toml"))
    assert "ISA+" in air_text(high) and "barometer reads climbs 9 % short" in air_warning(high)
    assert air_warning(low) == ""


def test_describe_refuses_what_a_run_refuses_before_planning(write_scene, tmp_path, capsys):
    # a pack at or below the landing reserve passed --describe and was refused by the run
    from conftest import BASE_SCENE

    scene = write_scene(BASE_SCENE + "[vehicle]\nbattery_soc = 0.2\n")
    assert main(["--scene", str(scene), "--describe"]) == 2
    assert "landing reserve" in capsys.readouterr().err
    gates = tmp_path / "g.toml"
    gates.write_text("[limits]\nmin_battery_reserve_frac = 0.1\n")  # as the run would fly it
    assert main(["--scene", str(scene), "--describe", "--gates", str(gates)]) == 0


def test_the_vehicle_line_says_when_vehicle_replaced_the_scenes(capsys):
    # real_dem's m300class carries 1 kg; --vehicle f450 flew none, and the line did not say so
    assert main(["--scene", "real_dem", "--vehicle", "f450", "--describe"]) == 0
    (line,) = [v for v in capsys.readouterr().out.splitlines() if v.startswith("vehicle")]
    assert line.endswith(
        "(from --vehicle; the scene's: m300class with 1 kg of payload, not carried)"
    )
    assert main(["--scene", "real_dem", "--describe"]) == 0
    assert "from --vehicle" not in capsys.readouterr().out
