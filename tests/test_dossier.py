"""The validation dossier: written by --dossier, made again from an old report, self-contained,
honest about what it lacks, and checked in a real headless browser (Chromium)."""

import json
import math
import re
import shutil
import subprocess
from html import escape
from pathlib import Path

import pytest

from validation import cli
from validation.dossier import num

SHORT = ["--scene", "paper", "--pop", "10", "--iterations", "3", "--nodes", "8", "--quiet"]
CHROMIUM = next(
    (shutil.which(n) for n in ("chromium", "chromium-browser") if shutil.which(n)), None
)
# anything that would make a browser fetch: an attribute, a CSS url() or @import naming a place
FETCHES = re.compile(
    r"""(?:\b(?:src|href|srcset|poster|action|data|background)\s*=\s*["']?\s*(?!data:)[a-z]+:|url\(\s*["']?(?!data:)|@import)""",
    re.I,
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    code = cli.main([*SHORT, "--dossier", "--no-recording", "--out", str(d)])
    return code, d


def test_the_run_writes_a_dossier_from_its_report(run):
    code, d = run
    html = (d / "dossier.html").read_text(encoding="utf-8")
    report = json.loads((d / "report.json").read_text())
    assert code == report["exit_code"]
    assert (d / "flight.npz").exists()
    for c in report["checks"]:  # every check, with its value and limit
        row = next(r for r in html.split("<tr") if f">{escape(c['name'])}</td>" in r)
        assert num(c["value"], c["unit"], 4) in row and num(c["limit"], c["unit"], 4) in row
    for section in ("Mission map", "Height above ground along the route", "Checks", "Dispersions",
                    "Battery and wind", "Provenance and reproduction"):  # fmt: skip
        assert section.upper() in html.upper(), section
    p = report["provenance"]
    assert p["scene_sha256"] in html and p["command"] in html and len(p["scene_sha256"]) == 64
    assert p["argv"] == [*SHORT, "--dossier", "--no-recording", "--out", str(d)]
    assert p["seeds"]["planner"] == report["seed"] and p["gains"]["pos_p"] > 0
    for name, version in report["versions"].items():
        assert f"{name} {version}" in html
    imgs = re.findall(r'<img src="data:image/png;base64,[A-Za-z0-9+/=]+" alt="([^"]+)"', html)
    assert {"mission map", "height profile", "battery and wind"} <= set(imgs)
    assert html.count("<img ") == len(imgs)
    assert not FETCHES.search(html) and "<script" not in html
    assert not re.search(r"https?://", html), "the dossier names a place on the network"


def test_made_again_from_the_old_report_is_the_same_file(run, tmp_path, capsys):
    _, d = run
    out = tmp_path / "again.html"
    assert cli.main(["dossier", str(d / "report.json"), "--out", str(out)]) == 0
    assert out.read_bytes() == (d / "dossier.html").read_bytes()
    assert f"dossier    {out}" in capsys.readouterr().out


def test_a_report_alone_says_what_it_cannot_show(run, tmp_path, capsys):
    _, d = run
    shutil.copy(d / "report.json", tmp_path / "report.json")
    assert cli.main(["dossier", str(tmp_path)]) == 0
    html = (tmp_path / "dossier.html").read_text()
    assert "holds no flight.npz" in html and "<img " not in html
    assert "no flight.npz beside the report" in capsys.readouterr().out


def test_a_run_without_a_flight_says_why(write_scene, tmp_path):
    wall = write_scene(replace={"size = [10.0, 20.0, 15.0]": "size = [10.0, 300.0, 500.0]"})
    out = tmp_path / "o"
    assert cli.main(["--scene", str(wall), *SHORT[2:], "--dossier", "--out", str(out)]) == 1
    report = json.loads((out / "report.json").read_text())
    assert report["flight"] is None
    html = (out / "dossier.html").read_text()
    assert "NOT FLYABLE" in html and "No flight." in html and "not feasible" in html
    assert 'alt="mission map"' in html  # the plan and the obstacles are still on the map


def test_dispersions_sensors_and_weather_are_shown_when_the_report_has_them(run, tmp_path):
    _, d = run
    report = json.loads((d / "report.json").read_text())
    flights = [{"index": i, "seed": 10 + i, "conditions": {"wind_mps": i / 2}, "flyable": i != 3,
                "failed": [] if i != 3 else ["flown_tilt"],
                "metrics": {"min_terrain_clearance_m": 0.3 + i / 100}} for i in range(20)]  # fmt: skip
    report["robustness"] = {
        "n": 20, "flyable": 19, "flyable_probability": 0.95, "ci95": [0.751, 0.999],
        "ci_method": "Clopper-Pearson", "distributions": {"wind": "uniform 0-10 m/s"},
        "failures": {"flown_tilt": 1}, "p50": {"max_tilt_deg": 12.0}, "p95": {"max_tilt_deg": 19.0},
        "p99": {"max_tilt_deg": 21.5}, "worst": {"index": 3, "seed": 13, "conditions": {"wind_mps": 1.5},
        "failed": ["flown_tilt"], "verdict": "unflyable"}, "flights": flights,
    }  # fmt: skip
    report["sensors"] = {"name": "rtk", "ideal": False, "gnss_sigma_m": 0.02}
    report["flight"]["navigation"] = {"rms_position_error_m": 0.03, "consistent": True}
    report["weather"] = {"temperature_c": -10.0}
    (tmp_path / "report.json").write_text(json.dumps(report))
    shutil.copy(d / "flight.npz", tmp_path / "flight.npz")
    assert cli.main(["dossier", str(tmp_path / "report.json"), "--quiet"]) == 0
    html = (tmp_path / "dossier.html").read_text()
    for text in ("0.95", "[0.751, 0.999]", "Clopper-Pearson", "uniform 0-10 m/s", "flown_tilt: 1",
                 "21.5", 'alt="dispersed flights"', "rtk", "rms_position_error_m", "-10 °C"):  # fmt: skip
        assert text in html, text


@pytest.mark.parametrize("case", ["missing", "not a report", "out is a folder"])
def test_bad_input_is_one_line_and_exit_2(run, tmp_path, capsys, case):
    _, d = run
    (tmp_path / "other.json").write_text('{"hello": 1}')
    argv = {"missing": [str(tmp_path / "nope.json")], "not a report": [str(tmp_path / "other.json")],
            "out is a folder": [str(d / "report.json"), "--out", str(tmp_path)]}[case]  # fmt: skip
    assert cli.main(["dossier", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("validate: error: ") and err.count("\n") == 1


# ------------------------------------------------------------------ in a real browser
PROBE = """<script>
window.addEventListener("load", () => {
  const r = {images: [...document.images].map(i => [i.alt, i.complete, i.naturalWidth]),
             scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth,
             height: document.documentElement.scrollHeight,
             fetched: performance.getEntriesByType("resource").map(e => e.name)};
  document.body.setAttribute("data-probe", JSON.stringify(r));
});
</script>"""
OFFLINE = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--proxy-server=http://127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND"]  # fmt: skip


def chromium(*args, timeout=120):
    return subprocess.run(
        [CHROMIUM, *OFFLINE, *args], capture_output=True, text=True, timeout=timeout
    )


def probe(html_path: Path, width: int) -> dict:
    """Load the page (network dead: a proxy on a closed port, no name resolves) and read back
    what the page script saw: each image's size, the page's width and height, what it fetched."""
    page = html_path.with_name(f"probe-{width}.html")
    page.write_text(html_path.read_text().replace("</body>", PROBE + "</body>"))
    proc = chromium(
        f"--window-size={width},900", "--virtual-time-budget=5000", "--dump-dom", page.as_uri()
    )
    m = re.search(r'data-probe="([^"]*)"', proc.stdout)
    assert m, proc.stderr[-2000:]
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def screenshot(html_path: Path, png: Path, width: int, height: int) -> Path:
    chromium(f"--window-size={width},{height}", f"--screenshot={png}", html_path.as_uri())
    return png


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium binary (apt-get install -y chromium)")
def test_in_a_headless_browser_every_image_loads_offline(run, tmp_path):
    from PIL import Image

    _, d = run
    html = d / "dossier.html"
    for width in (1280, 500):  # a desk screen, a phone in the hand
        r = probe(html, width)
        assert r["images"] and all(ok and w > 0 for _, ok, w in r["images"]), r["images"]
        assert r["fetched"] == [], r["fetched"]
        assert r["scrollWidth"] <= r["innerWidth"], f"the page is wider than a {width} px window"
        png = screenshot(html, tmp_path / f"dossier-{width}.png", width, min(r["height"], 12000))
        img = Image.open(png).convert("L")
        assert img.size == (width, min(r["height"], 12000))
        lo, hi = img.getextrema()
        assert hi - lo > 100, "the screenshot is blank"


def test_each_violation_is_marked_in_the_recording(tmp_path):
    """A pin at its place, a text entry at its time and a named moment for every failed check."""
    from rerun.chunk import RrdReader

    gates = tmp_path / "strict.toml"
    gates.write_text("[limits]\nmax_tilt_deg = 5.0\nmax_cross_track_m = 0.01\n")
    out = tmp_path / "o"
    assert cli.main([*SHORT, "--gates", str(gates), "--out", str(out)]) == 1
    report = json.loads((out / "report.json").read_text())
    failed = [c for c in report["checks"] if not c["passed"]]
    assert {"flown_tilt", "cross_track"} <= {c["id"] for c in failed}
    by = {}
    for ch in RrdReader(str(out / "paper.rrd")).stream().to_chunks():
        by.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    texts = [
        t for b in by["/violations"] for row in b.column("TextLog:text").to_pylist() for t in row
    ]
    markers = []  # (place, label lines) of every marker; each has its pin
    for path, batches in by.items():
        if path.startswith("/world/violations/") and not path.endswith("/pin"):
            assert f"{path}/pin" in by
            for b in batches:
                for pts, labels in zip(
                    b.column("Points3D:positions").to_pylist(),
                    b.column("Points3D:labels").to_pylist(),
                    strict=True,
                ):
                    markers.append((pts[0], labels[0].split("\n")))
    radius = max(1.0, report["scene"]["extent_m"][0] / 300)
    for c in failed:  # named on a marker at its place (checks failed at one place share one)
        near = [lines for where, lines in markers if math.dist(where, c["where"]) <= 3 * radius]
        assert any(line.startswith(c["name"] + ":") for lines in near for line in lines)
        assert all(len(lines) <= 5 for lines in near)  # at most 4 checks and a count
        assert any(t.startswith(c["name"] + ":") and f"t = {c['when']:.2f} s" in t for t in texts)
        states = [
            s for b in by[f"/events/{c['id']}"] for s in b.column("StateChange:state").to_pylist()
        ]
        assert [c["name"]] in states and [""] in states


def test_checks_failed_at_one_place_share_one_short_label():
    """A crash fails several checks at one place: one marker names them, a line each, without the
    details (they are in the text log), at most LABEL_LINES of them and a count of the rest."""
    from types import SimpleNamespace

    from validation import recording_events as ev

    def failed(name, where):
        return SimpleNamespace(
            name=name, value=-1.25, unit="m", kind="min", limit=5.0, when=608.07,
            detail="crashed into the terrain; cut short from t = 528.4 s", where=where,
        )  # fmt: skip

    crash = [failed(f"check {k}", (100.0 + k, 200.0, 300.0)) for k in range(6)]
    apart = failed("far away", (900.0, 200.0, 300.0))
    groups = ev.places([*crash, apart], radius=10.0)
    assert [len(m) for _, m in groups] == [6, 1] and groups[0][0] == (100.0, 200.0, 300.0)
    lines = ev.label(groups[0][1]).split("\n")
    assert lines[:4] == [f"check {k}: -1.25 m (limit ≥ 5)" for k in range(4)]
    assert lines[4] == "and 2 more (the violations log)" and len(lines) == ev.LABEL_LINES + 1
    assert "crashed" not in ev.label(groups[0][1]) and "crashed" in ev.describe(crash[0])


def test_out_is_an_html_page_never_the_runs_own_files(run, tmp_path, capsys):
    _, d = run
    a = tmp_path / "a"
    shutil.copytree(d, a)
    before = (a / "flight.npz").read_bytes()
    assert cli.main(["dossier", str(a), "--out", str(a / "flight.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ending in .html" in err and "Traceback" not in err
    assert (a / "flight.npz").read_bytes() == before
    # a flight.npz there but not one is said to be unreadable, not absent
    (a / "flight.npz").write_text("<html>not a flight</html>")
    assert cli.main(["dossier", str(a)]) == 0
    assert "cannot be read as one" in (a / "dossier.html").read_text()
    assert "cannot be read as one" in capsys.readouterr().out
