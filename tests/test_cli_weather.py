"""The weather as `validate` reports it: which gusts the flight met, a gust after the flight's
end, turbulence_wind without turbulence, a repeated --wind option."""

from __future__ import annotations

import json

import pytest
from conftest import CLI_SCENE as BASE
from conftest import QUICK

from psoba.scene import Gust, Wind
from validation import cli
from validation.cli_args import parse_wind
from validation.weather_text import describe_wind, gusts_met, w20_warning


def test_a_gust_after_the_flight_is_not_met_and_warned_of(base, tmp_path, capsys):
    argv = ["--scene", str(base), *QUICK, "--out", str(tmp_path)]
    assert cli.main([*argv, "--wind", "gust=3000,15,1,0", "--wind", "gust=20,3,1,0"]) == 0
    cap = capsys.readouterr()
    (warning,) = cap.err.strip().splitlines()
    assert warning.startswith("validate: warning: 1 gust(s) start after the planned flight ends")
    assert "3000 s" in warning
    (flight,) = [v for v in cap.out.splitlines() if v.startswith("flight ")]
    assert "gust 15 m/s from the west at 3000 s (not met: the flight ended at" in flight
    assert "gust 3 m/s from the west at 20 s (met)" in flight
    gusts = json.loads((tmp_path / "report.json").read_text())["wind"]["gusts"]
    assert [(g["start_s"], g["met"]) for g in gusts] == [(3000.0, False), (20.0, True)]


def test_gusts_met_by_their_start():
    w = Wind(
        gusts=(
            Gust(10.0, 1.0, 2.0, 5.0, (1.0, 0.0, 0.0)),
            Gust(60.0, 1.0, 2.0, 5.0, (1.0, 0.0, 0.0)),
        )
    )
    assert gusts_met(w, 54.4) == [True, False]
    assert gusts_met(w, None) == [False, False]
    assert "(met)" not in describe_wind(w)  # before a flight nothing is said of meeting them


def test_turbulence_wind_without_turbulence_is_warned_of():
    warning = w20_warning(Wind(turbulence=0, turbulence_wind_mps=30.0))
    assert warning is not None and "no turbulence is flown" in warning
    assert w20_warning(Wind()) is None
    assert w20_warning(parse_wind(["turbulence=0"])) is None  # severity 0 alone: nothing to say


def test_turbulence_wind_without_turbulence_in_a_scene_file(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(BASE + "[wind]\nturbulence_wind = 30.0\n")
    assert cli.main(["--scene", str(p), "--describe"]) == 0
    lines = [v for v in capsys.readouterr().out.splitlines() if v.startswith("warning")]
    assert len(lines) == 1 and "turbulence_wind 30 m/s without turbulence" in lines[0]


@pytest.mark.parametrize("key, a, b", [("steady", "3,0", "0,3"), ("turbulence", "1", "2,5")])
def test_a_repeated_wind_option_is_refused(key, a, b):
    with pytest.raises(cli.UsageError, match=f"--wind {key}= given twice"):
        parse_wind([f"{key}={a}", f"{key}={b}"])
    assert parse_wind([f"{key}={a}", "gust=5,3,1,0", "gust=9,3,1,0"])  # gusts add up


@pytest.mark.parametrize("other", ["steady=8,0", "turbulence=3,10", "gust=5,3,1,0"])
def test_calm_with_any_wind_is_refused(other):
    # the wind would have been flown although the command also says calm
    for specs in (["calm", other], [other, "calm"]):
        with pytest.raises(cli.UsageError, match=f"--wind calm given with --wind {other}"):
            parse_wind(specs)
    assert parse_wind(["calm", "calm"]) == parse_wind(["calm"])


def test_a_gust_with_a_vertical_part_says_so():
    # "gust 5 m/s from the southwest" for a gust 4.6 m/s across and 1.9 m/s up
    from validation.weather_text import describe_wind

    words = describe_wind(parse_wind(["gust=20,5,3,4,2,1,3"]))
    assert "gust 5 m/s (4.6 m/s from the southwest, 1.9 m/s upward) at 20 s" in words
    assert "gust 5 m/s from the southwest at 20 s" in describe_wind(parse_wind(["gust=20,5,3,4"]))
