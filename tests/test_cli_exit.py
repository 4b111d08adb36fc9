"""What decides `validate`'s exit status and what its verdict line says with dispersed flights;
what report.json's attempts say of them; `--describe` with the weather and vehicle given."""

from __future__ import annotations

import contextlib
import io
import json

import pytest
from conftest import QUICK

from validation import cli


@pytest.fixture(scope="module")
def windy(base, tmp_path_factory):
    """The F450 in 8 m/s: the nominal flight within its 10 m/s, one of six dispersed ones not."""
    out = tmp_path_factory.mktemp("windy")
    argv = ["--scene", str(base), *QUICK, "--dispersions", "6", "--workers", "1"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = cli.main([*argv, "--wind", "steady=8,0", "--out", str(out)])
    return code, buf.getvalue(), json.loads((out / "report.json").read_text())


def test_a_dispersed_failure_does_not_fail_the_exit_and_no_gate_is_blamed(windy):
    code, text, r = windy
    assert r["verdict"] == "flyable" and r["gates"] == []
    assert r["robustness"]["failures"] == {"mean_wind": 1}  # the case this test is about
    assert code == 0 and r["exit_code"] == 0
    (line,) = [v for v in text.splitlines() if v.startswith("verdict")]
    assert "gate" not in line
    assert "1 of 6 dispersed flights failed mean_wind; not replanned (--replan 0)" in line


def test_the_actionable_record_gives_the_failing_dispersed_flights_value(windy):
    _, _, r = windy
    (f,) = r["attempts"][0]["actionable"]
    assert f["source"] == "dispersions" and f["check"] == "mean_wind"
    nominal = next(c for c in r["checks"] if c["id"] == "mean_wind")
    assert nominal["passed"] and f["value"] != nominal["value"]
    failing = [d for d in r["robustness"]["flights"] if "mean_wind" in d["failed"]]
    (worst,) = failing
    assert f["flight"] == worst["index"]
    assert f["value"] == worst["failed_checks"]["mean_wind"]["value"] > f["limit"] == 10.0


def test_dispersion_seed_is_null_without_dispersions_and_set_with_them(base, windy, tmp_path):
    assert windy[2]["attempts"][0]["dispersion_seed"] == 1
    code = cli.main(["--scene", str(base), *QUICK, "--quiet", "--out", str(tmp_path)])
    assert code == 0
    r = json.loads((tmp_path / "report.json").read_text())
    assert [a["dispersion_seed"] for a in r["attempts"]] == [None]


def test_describe_says_the_weather_given(base, capsys):
    assert cli.main(["--scene", str(base), "--describe", "--wind", "steady=0,10"]) == 0
    out = capsys.readouterr().out
    assert "weather    10 m/s from the south (from --wind; the scene's: calm)" in out


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--wind", "bogus"], "--wind 'bogus': unknown"),
        (["--vehicle", "nosuch"], "nosuch"),
        (["--wind", "steady=1,2", "--wind", "steady=3,4"], "--wind steady= given twice"),
    ],
)
def test_describe_refuses_what_a_run_refuses(base, capsys, extra, words):
    assert cli.main(["--scene", str(base), "--describe", *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and words in err


def test_the_verdict_line_names_a_dispersed_crash_first():
    # the failures replanning can act on left a dispersed crash out of the line
    from types import SimpleNamespace

    from validation.replan import dispersed_note

    entry = {
        "chosen": True, "flyable": False, "verdict": "flyable", "outcome": "not replanned (--replan 0)",
        "robustness": {"n": 3, "flyable": 1, "failures": {"cross_track": 1, "crash_or_loss_of_control": 1}},
        "actionable": [{"check": "cross_track", "count": 1, "source": "dispersions"}],
    }  # fmt: skip
    note = dispersed_note(SimpleNamespace(attempts=[SimpleNamespace(entry=entry)]))
    assert note.startswith("1 of 3 dispersed flights crashed or lost control; ")
    assert "1 of 3 dispersed flights failed cross_track; not replanned" in note
