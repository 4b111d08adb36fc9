"""Small inputs refused or said plainly: a scene description that would print as more than one
line, a steady wind over its range by its speed (not each axis), a plan-only campaign given a
flight's options, and a failure with replanning switched off."""

import json

import pytest
from conftest import QUICK

from psoba.errors import InputError, SceneError
from psoba.scene import Wind, load_scene
from validation import cli


@pytest.mark.parametrize("text", ["ok\\nverdict    FLYABLE", "red \\u001b[31m", "tab\\there"])
def test_a_description_is_one_line_of_plain_text(write_scene, text):
    path = write_scene(replace={'name = "flat"': f'name = "flat"\ndescription = "{text}"'})
    with pytest.raises(SceneError, match="description: holds a line break or a control"):
        load_scene(path)
    plain = write_scene(replace={'name = "flat"': 'name = "flat"\ndescription = "Main St."'})
    assert load_scene(plain).description == "Main St."


def test_the_steady_winds_range_bounds_its_horizontal_speed():
    Wind(steady_mps=(42.0, 42.0, 0.0))  # 59.4 m/s: within
    with pytest.raises(InputError, match=r"horizontal speed = 84\.85"):
        Wind(steady_mps=(60.0, 60.0, 0.0))


def test_a_plan_only_campaign_refuses_a_flights_options(tmp_path, capsys):
    for extra in (["--sensors", "rtk"], ["--wind", "steady=5,0"]):
        argv = ["campaign", "--scene", "paper", "--no-fly", "--runs", "1", *extra]
        assert cli.main([*argv, "--out", str(tmp_path / "c")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is for flights" in err[0], err
    assert not (tmp_path / "c").exists()


def test_with_replanning_off_a_failure_is_not_out_of_attempts(base, tmp_path):
    # 12 m/s of steady wind against the F450's 10 m/s: mean_wind fails, which a replan acts on
    argv = [
        "--scene",
        str(base),
        *QUICK,
        "--quiet",
        "--wind",
        "steady=12,0",
        "--out",
        str(tmp_path),
    ]
    assert cli.main(argv) == 1
    (attempt,) = json.loads((tmp_path / "report.json").read_text())["attempts"]
    assert attempt["outcome"].startswith("not replanned (--replan 0): ")
    assert "mean_wind" in attempt["outcome"] and "out of attempts" not in attempt["outcome"]
