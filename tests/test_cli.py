"""The validate command: the scene summary, and one-line errors with exit status 2."""

import subprocess
import sys

import pytest

from validation.cli import main


def test_real_dem_summary(capsys):
    assert main(["--scene", "real_dem", "--describe"]) == 0
    out = capsys.readouterr().out
    assert "builtin:jacksboro" in out
    assert "7.00 km × 6.00 km" in out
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
