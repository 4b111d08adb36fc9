"""Input `validate` refuses or words with care: gates [limits] that contradict the scene, a scene
file's [vehicle] payload or charge, compare's --out, the direct line's share under the terrain."""

from __future__ import annotations

import dataclasses

import pytest
from conftest import CLI_SCENE as BASE

import psoba.scene
from psoba.scene import load_scene
from validation import cli
from validation.cli_text import _share, scene_summary

QUICK = ["--pop", "10", "--iterations", "3", "--replan", "0", "--no-recording", "--quiet"]


@pytest.fixture()
def base(tmp_path):
    p = tmp_path / "base.toml"
    p.write_text(BASE)
    return p


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    "limits, words",
    [
        ("ceiling_agl_m = 0.0", "[limits] ceiling_agl_m = 0: no flight is below it"),
        (
            "min_clearance_m = 1000.0",
            "a minimum clearance of 1000 m at or above the ceiling of 60 m",
        ),
        ("min_clearance_m = 60.0", "a minimum clearance of 60 m at or above the ceiling of 60 m"),
        ("ceiling_agl_m = 2.0", "a minimum clearance of 3 m at or above the ceiling of 2 m"),
    ],
)
def test_gate_limits_that_contradict_the_scene_are_refused(base, tmp_path, capsys, limits, words):
    gates = tmp_path / "g.toml"
    gates.write_text(f"[limits]\n{limits}\n")
    out = tmp_path / "o"
    argv = ["--scene", str(base), *QUICK, "--gates", str(gates), "--out", str(out)]
    assert cli.main(argv) == 2
    line = one_line(capsys.readouterr().err)
    assert str(gates) in line and words in line
    assert not out.exists() or not any(out.iterdir())  # refused before anything was made


@pytest.mark.parametrize(
    "table, words",
    [
        (
            'model = "m300class"\npayload_kg = 3.0',
            "vehicle.payload_kg: 3.0 kg is too much: m300class carries at most 2.7 kg",
        ),
        (
            'model = "f450"\npayload_kg = 0.5',
            "vehicle.payload_kg: 0.5 kg is too much: f450 carries no payload",
        ),
    ],
)
@pytest.mark.parametrize("describe", [True, False])
def test_a_scene_files_vehicle_error_names_the_file_key_and_fix(
    tmp_path, capsys, table, words, describe
):
    p = tmp_path / "v.toml"
    p.write_text(BASE + f"[vehicle]\n{table}\n")
    argv = ["--scene", str(p), "--describe"] if describe else ["--scene", str(p), *QUICK]
    assert cli.main([*argv, "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"validate: error: {p}: ") and words in line and "; give " in line


def test_the_direct_lines_share_under_the_terrain(base, monkeypatch):
    assert [_share(f) for f in (0.0, 0.0005, 0.005, 0.01, 0.5, 0.996, 1.0)] == [
        "0 %", "< 1 %", "< 1 %", "1 %", "50 %", "> 99 %", "100 %",
    ]  # fmt: skip
    scene = load_scene(str(base))
    survey = psoba.scene.survey_straight_line(scene)
    tiny = dataclasses.replace(survey, under_terrain_frac=0.0005, max_depth_m=35.0)
    monkeypatch.setattr(psoba.scene, "survey_straight_line", lambda sc: tiny)
    assert "< 1 % of it under the terrain (up to 35.0 m deep)" in scene_summary(scene)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    (d / "base.toml").write_text(BASE)
    assert cli.main(["--scene", str(d / "base.toml"), *QUICK, "--out", str(d / "r")]) == 0
    return d / "r"


def test_compare_out_a_folder_names_a_recording(run, tmp_path, capsys):
    assert cli.main(["compare", str(run), str(run), "--out", str(tmp_path)]) == 2
    line = one_line(capsys.readouterr().err)
    assert "is a folder" in line and ".rrd" in line and "junit" not in line


def test_compare_does_not_overwrite_a_file_that_is_not_a_recording(run, tmp_path, capsys):
    other = tmp_path / "notes.txt"
    other.write_text("mine")
    assert cli.main(["compare", str(run), str(run), "--out", str(other)]) == 2
    assert "give a file name ending in .rrd" in one_line(capsys.readouterr().err)
    assert other.read_text() == "mine"
