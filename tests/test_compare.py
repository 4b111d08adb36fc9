"""validate compare: two seeds and two vehicles side by side, the joint recording, exit codes by
the gates, campaigns, and bad input."""

import json
import shutil

import numpy as np
import pytest

from validation import cli
from validation.compare_recording import partings
from validation.gates import REPORT_METRICS, direction, metric

SHORT = ["--scene", "paper", "--pop", "10", "--iterations", "3", "--nodes", "8", "--quiet"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Short paper flights: seeds 1 and 2 on the F450, seed 1 on the m300class."""
    out = {}
    for name, extra in (("s1", ["--seed", "1"]), ("s2", ["--seed", "2"]),
                        ("m300", ["--seed", "1", "--vehicle", "m300class"])):  # fmt: skip
        d = tmp_path_factory.mktemp(name)
        cli.main([*SHORT, *extra, "--out", str(d), "--no-recording"])
        out[name] = d
    return out


def compare(argv, capsys):
    code = cli.main(["compare", *map(str, argv)])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def report(d):
    return json.loads((d / "report.json").read_text())


def gates_file(tmp_path, lines):
    p = tmp_path / "gates.toml"
    p.write_text("[baseline]\n" + "\n".join(lines) + "\n")
    return p


def test_two_seeds_table_and_joint_recording(runs, tmp_path, capsys):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "cmp.rrd"
    code, out, err = compare([runs["s1"], runs["s2"], "--out", rrd], capsys)
    assert code in (0, 1) and "WARNING" not in err
    head = out.split("metrics and checks")[0]
    for key in (
        "seed",
        "provenance.seeds.planner",
        "provenance.seeds.turbulence",
        "provenance.command",
    ):
        assert f"  {key} " in head, key
    assert "vehicle.model" not in head and "provenance.scene_sha256" not in head
    a, b = report(runs["s1"]), report(runs["s2"])
    for c in a["checks"]:  # every check of both, with both values
        line = next(ln for ln in out.splitlines() if ln.startswith(f"  check {c['id']} "))
        other = next(x for x in b["checks"] if x["id"] == c["id"])
        assert f"{other['value']:.6g}" in line and f"{c['value']:.6g}" in line
    for name in ("plan.cost", "flight.max_tilt_deg", "flight.energy_used_Wh"):
        assert f"  {name} " in out
    by = {}
    for ch in RrdReader(str(rrd)).stream().to_chunks():
        by.setdefault(ch.entity_path, []).append(ch)
    for ent in ("/world/terrain", "/a/plan", "/a/track", "/b/plan", "/b/track", "/a/vehicle",
                "/metrics/tilt/a", "/metrics/tilt/b", "/metrics/separation/distance", "/events"):  # fmt: skip
        assert ent in by, ent
    batches = [c.to_record_batch() for c in by["/metrics/tilt/a"]]
    tilt = np.concatenate(
        [
            b.column("Scalars:scalars").to_pylist()
            for b in batches
            if "Scalars:scalars" in b.schema.names
        ]
    )
    assert len(tilt) > 10
    assert (
        tilt.max() <= a["flight"]["max_tilt_deg"] + 1e-9
    )  # flight.npz's 10 Hz series of the same flight
    if (
        "tracks     part at" in out
    ):  # the plans of two seeds differ: where the tracks part is marked
        assert "/parting/0" in by and "/moments/part_0" in by


def test_two_vehicles_are_the_settings_that_differ(runs, tmp_path, capsys):
    code, out, _ = compare([runs["s1"], runs["m300"], "--no-recording"], capsys)
    head = out.split("metrics and checks")[0]
    line = next(ln for ln in head.splitlines() if ln.startswith("  vehicle.model "))
    assert "f450" in line and "m300class" in line
    assert "  provenance.gains.rate_p " in head and "  limits.max_tilt_deg " in head
    assert "  seed " not in head
    a, b = report(runs["s1"]), report(runs["m300"])
    expect = 1 if (a["verdict"] == "flyable" and b["verdict"] != "flyable") else None
    if expect is not None:
        assert code == 1 and "verdict" in out


def test_exit_codes_follow_the_gates(runs, tmp_path, capsys):
    a, b = report(runs["s1"]), report(runs["s2"])
    worse = [m for m in REPORT_METRICS if "time" not in m and "real_time" not in m
             and metric(a, m) is not None and metric(b, m) is not None
             and (metric(b, m) - metric(a, m)) * (1 if direction(m) == "lower" else -1) > 1e-9]  # fmt: skip
    assert worse, "seed 2 is better than seed 1 in every metric: pick other seeds"
    m = worse[0]
    tight = gates_file(tmp_path, [f'"{m}" = {{ abs = 0.0 }}'])
    code, out, _ = compare([runs["s1"], runs["s2"], "--gates", tight, "--no-recording"], capsys)
    assert code == 1 and f"  {m} " in out and "WORSE" in out
    loose = gates_file(tmp_path, [f'"{m}" = {{ abs = 1e9 }}'])
    code, out, _ = compare([runs["s1"], runs["s2"], "--gates", loose, "--no-recording"], capsys)
    verdict_flip = a["verdict"] == "flyable" and b["verdict"] != "flyable"
    new_fail = {c["id"] for c in b["checks"] if not c["passed"]} - {
        c["id"] for c in a["checks"] if not c["passed"]
    }
    assert code == (1 if verdict_flip or new_fail else 0), out
    # a run against itself moves nothing, whatever the tolerances
    code, out, _ = compare(
        [runs["s1"], runs["s1"] / "report.json", "--gates", tight, "--no-recording"], capsys
    )
    assert code == 0 and "settings that differ (0;" in out


def test_report_files_alone_and_different_scenes(runs, tmp_path, write_scene, capsys):
    lone = tmp_path / "lone"
    lone.mkdir()
    shutil.copy(runs["s2"] / "report.json", lone / "report.json")  # no flight.npz beside it
    code, out, _ = compare([runs["s1"] / "report.json", lone, "--out", tmp_path / "x.rrd"], capsys)
    assert code in (0, 1) and "recording  not written: lone has no flight.npz" in out
    assert not (tmp_path / "x.rrd").exists()
    other = tmp_path / "flat"
    cli.main(["--scene", str(write_scene()), "--pop", "10", "--iterations", "3", "--nodes", "8",
              "--quiet", "--no-recording", "--out", str(other)])  # fmt: skip
    code, out, err = compare([runs["s1"], other, "--no-recording"], capsys)
    assert code in (0, 1)
    assert (
        err.count("\n") == 1 and "WARNING: A and B are of different scenes (paper and flat)" in err
    )
    assert out.startswith("WARNING: A and B are of different scenes")


@pytest.mark.parametrize("case", ["not a run", "missing", "run and campaign", "bad gates", "apart"])
def test_bad_input_is_one_line_and_exit_2(runs, tmp_path, capsys, case):
    camp = tmp_path / "camp"
    camp.mkdir()
    (camp / "campaign.json").write_text(
        json.dumps({"format": 1, "spec": {"scene": "paper"}, "summary": {"algorithms": {}}})
    )
    bad = tmp_path / "bad.toml"
    bad.write_text('[baseline]\n"plan.nonsense" = { abs = 1 }\n')
    argv = {
        "not a run": [tmp_path, runs["s1"]],
        "missing": [runs["s1"], tmp_path / "nowhere"],
        "run and campaign": [runs["s1"], camp],
        "bad gates": [runs["s1"], runs["s2"], "--gates", bad],
        "apart": [runs["s1"], runs["s2"], "--apart", "-3"],
    }[case]
    code, out, err = compare(argv, capsys)
    assert code == 2 and out == ""
    assert err.startswith("validate: error: ") and err.count("\n") == 1 and "Traceback" not in err
    if case == "not a run":
        assert "is not a run folder" in err


def test_two_campaigns_by_their_gates(tmp_path, capsys):
    base = ["campaign", "--scene", "paper", "--runs", "2", "--no-fly", "--pop", "10", "--iterations",
            "3", "--nodes", "8", "--workers", "1", "--algorithms", "psoba", "--quiet"]  # fmt: skip
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main([*base, "--seed", "5", "--out", str(a)]) == 0
    assert cli.main([*base, "--seed", "6", "--out", str(b)]) == 0
    capsys.readouterr()
    code, out, _ = compare([a, b], capsys)
    assert code == 0 and "spec.seed" in out and "psoba.mean_cost" in out
    ca, cb = (
        json.loads((d / "campaign.json").read_text())["summary"]["algorithms"]["psoba"]["mean_cost"]
        for d in (a, b)
    )
    g = tmp_path / "g.toml"
    g.write_text('[baseline]\n"psoba.mean_cost" = { abs = 0.0 }\n')
    code, out, _ = (
        compare([a, b, "--gates", g], capsys) if cb > ca else compare([b, a, "--gates", g], capsys)
    )
    assert code == 1 and "WORSE" in out


def _fd(t, pos):
    return {"t": t, "pos": pos}


def test_partings_find_where_the_tracks_leave_each_other():
    t = np.arange(0, 20, 0.1)
    a = np.column_stack([t, np.zeros_like(t), np.full_like(t, 10.0)])
    b = a.copy()
    off = (t >= 5) & (t < 12)
    a[off, 1] = 8.0  # A leaves B's track by 8 m from t = 5 s to 12 s
    found = partings(_fd(t, a), _fd(t, b), apart=3.0)
    assert len(found) == 1
    p = found[0]
    assert p["t"] == pytest.approx(5.0) and p["back"] == pytest.approx(12.0)
    assert p["most"] == pytest.approx(8.0, abs=0.05)
    assert partings(_fd(t, a), _fd(t, b), apart=9.0) == []


@pytest.mark.parametrize("checks", ["x", [1], [{"passed": True}], None])
def test_a_report_whose_checks_are_not_checks_is_one_line(runs, tmp_path, capsys, checks):
    doc = report(runs["s1"])
    doc["checks"] = checks
    a = tmp_path / "a.json"
    a.write_text(json.dumps(doc))
    code, out, err = compare([a, runs["s2"], "--no-recording"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert '"checks" is' in err and "not a list of checks" in err


@pytest.mark.parametrize("case", ["folder", "not .rrd", "not a recording"])
def test_out_is_a_recording_and_no_other_file_is_overwritten(runs, tmp_path, capsys, case):
    target = {
        "folder": tmp_path / "d",
        "not .rrd": tmp_path / "notes.txt",
        "not a recording": tmp_path / "old.rrd",
    }[case]
    if case == "folder":
        target.mkdir()
    else:
        target.write_text("someone's file\n")
    code, out, err = compare([runs["s1"], runs["s2"], "--out", target], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert str(target) in err
    if case == "folder":
        assert "junit" not in err and str(target / "compare-") in err and ".rrd" in err
    else:
        assert target.read_text() == "someone's file\n"


def test_out_onto_a_compared_runs_own_recording_is_refused(runs, tmp_path, capsys):
    # a run folder's recording is that run's (its report names it): never the comparison's
    a = tmp_path / "a"
    shutil.copytree(runs["s1"], a)
    own = a / "paper.rrd"
    own.write_bytes(b"run A's recording")
    code, out, err = compare([a, runs["s2"], "--out", own], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert "would overwrite a file of run A's folder" in err
    assert own.read_bytes() == b"run A's recording"


def test_a_metric_b_holds_as_text_fails_its_tolerance(runs, tmp_path, capsys):
    # once "differs", its tolerance skipped and exit 0 (--baseline refuses such a report)
    b = tmp_path / "b"
    shutil.copytree(runs["s1"], b)
    doc = json.loads((b / "report.json").read_text())
    doc["flight"]["max_tilt_deg"] = str(doc["flight"]["max_tilt_deg"])
    (b / "report.json").write_text(json.dumps(doc))
    code, out, _ = compare([runs["s1"], b, "--no-recording"], capsys)
    (row,) = [r for r in out.splitlines() if r.strip().startswith("flight.max_tilt_deg")]
    assert code == 1 and "WORSE" in row, out
