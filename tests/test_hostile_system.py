"""What a hostile but realistic user does to the commands' surroundings: output paths, signals,
streams and encodings, coordinate systems that lie, resources.

One table, ``CASES``. Each case prepares its files, runs ``validate`` (in this process, or as a
real process where the process itself is what is tested: signals, pipes, devices, encodings)
and states the exit status, how many lines standard error holds and the words they must hold.
Every case is checked for the same things: that status, no traceback, the words, and that
nothing is left that looks finished (no report.json, campaign.json, recording or JUnit file, no
staging folder) unless the case is one whose run completes, whose files must then be whole.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from geotiff import write_geotiff
from rasterio.transform import from_origin

from validation import cli

ROOT = Path(__file__).resolve().parent.parent
SMALL = ["--pop", "10", "--iterations", "3", "--nodes", "8"]
RUN = ["--scene", "paper", *SMALL, "--no-recording"]
# long enough to be stopped while planning
LONG = ["--scene", "paper", "--pop", "20", "--iterations", "3000", "--nodes", "8"]
CAMPAIGN = ["campaign", "--scene", "paper", "--algorithms", "ba", "--no-fly", *SMALL]
FINISHED = ("report.json", "*.rrd", "junit*.xml", "campaign.json", "campaign.csv", "*.png")


@dataclass
class Case:
    id: str
    klass: int  # the case's group, a label in the test ids: 2 outputs, 3 signals, 4 streams, 5 CRS, 6 resources
    argv: object  # list, or a function of the case's folder returning one
    code: int | str  # the exit status, or "run" for the status the run's report.json states
    words: tuple[str, ...] = ()
    lines: int = 1  # lines on stderr
    process: dict = field(default_factory=dict)  # run as a process; see run_process
    completes: bool = False  # the run finishes: its files are whole
    check: object = None  # a function (folder, result) with more assertions
    folders: tuple[str, ...] = ()  # folders made before the run, relative to the case's
    setup: object = None  # a function (folder, monkeypatch) run first; returns a note


# ------------------------------------------------------------------ files the cases make
def write_tif(path, crs, origin, cell, n=40):
    y, x = np.mgrid[0:n, 0:n]
    elev = (300.0 + 0.5 * x + 0.2 * y).astype(np.float32)
    write_geotiff(path, elev, from_origin(*origin, cell, cell), crs)


def dem_scene(d: Path, crs, origin, cell, n=40, goal=500.0, window="") -> list[str]:
    write_tif(d / "dem.tif", crs, origin, cell, n)
    (d / "dem.toml").write_text(
        f'name = "dem"\n[terrain]\ndem = "dem.tif"\n{window}\n'
        f"[mission]\nstart = [10.0, 10.0, 20.0]\ngoal = [{goal}, {goal}, 20.0]\n"
    )
    return ["--scene", str(d / "dem.toml")]


def named_scene(d: Path, name: str) -> list[str]:
    (d / "s.toml").write_text(
        f"name = {json.dumps(name)}\n[terrain]\nextent = [100.0, 100.0]\n"
        "[mission]\nstart = [10.0, 10.0, 5.0]\ngoal = [90.0, 90.0, 5.0]\n"
    )
    return ["--scene", str(d / "s.toml"), *SMALL, "--out", str(d / "o")]


def mercator(lon, lat):
    from rasterio.warp import transform

    x, y = transform("EPSG:4326", "EPSG:3857", [lon], [lat])
    return x[0], y[0]


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def stale_stages(d: Path, monkeypatch) -> dict:
    dead = dead_pid()
    for name in (f".validate-{dead}", ".validate-1", ".validate-x", ".validate-1x"):
        (d / "o" / name).mkdir(parents=True)
    return {"dead": dead}


def small_node_budget(d: Path, monkeypatch) -> None:
    monkeypatch.setattr("psoba.dem.MAX_DEM_NODES", 2601)  # 150 × 150 nodes would be 22 500


# ------------------------------------------------------------------ extra assertions
def stale_stage_removed(d: Path, result) -> None:
    o = d / "o"
    assert not (o / f".validate-{result.note['dead']}").exists(), "the dead process's stage is left"
    assert (o / ".validate-1").is_dir(), "a live process's stage was removed"  # pid 1 lives
    assert (o / ".validate-x").is_dir() and (o / ".validate-1x").is_dir(), "not of the pattern"


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state not in ("Z", "X")  # a zombie is dead (whoever adopted it has not reaped it)


def workers_gone(d: Path, result) -> None:
    assert result.children, "the campaign had no worker processes"
    # a worker closes its files (the pipes) a moment before it is dead: wait for that moment
    deadline = time.monotonic() + 30  # a safety net, not a measurement
    while any(alive(pid) for pid in result.children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in result.children if alive(pid)], "a worker outlived the campaign"


def partial_kept(d: Path, result) -> None:
    workers_gone(d, result)
    data = json.loads((d / "o" / "campaign.partial.json").read_text())
    assert data["interrupted"] is True and 1 <= len(data["rows"]) < 200
    assert all(r["status"] == "ok" for r in data["rows"])
    assert (d / "o" / "campaign.partial.csv").exists()


def ascii_summary(d: Path, result) -> None:
    assert result.out.isascii() and ">=" in result.out and " deg" in result.out


def cp1252_summary(d: Path, result) -> None:
    assert ">=" in result.out and "°" in result.out  # cp1252 has the degree sign


def one_process(d: Path, result) -> None:
    data = json.loads((d / "o" / "campaign.json").read_text())
    assert data["executor"] == "1 local process(es)" and len(data["rows"]) == 1


def ground_metres(d: Path, result) -> None:
    # 39 cells of 30 Mercator metres at 36° N are 947 m on the ground, not 1170
    assert "EPSG:3857 reprojected to ground metres" in result.out
    assert "947.6 m × 94" in result.out and "1.17 km" not in result.out


def decimated(d: Path, result) -> None:
    assert "decimated to stay within 2,601 nodes: nodes 3 cells apart" in result.out
    assert "51 × 51 nodes at 3.0 × 3.0 m" in result.out


def full_resolution(d: Path, result) -> None:
    assert "decimated" not in result.out and "41 × 41 nodes at 1.0 × 1.0 m" in result.out


CASES = [
    # 2 -- everything a run writes is checked before the work
    Case(
        "junit-is-a-folder",
        2,
        lambda d: [*RUN, "--out", str(d / "o"), "--junit", str(d / "j")],
        2,
        ("--junit", "is a folder"),
        folders=("j",),
    ),
    Case(
        "report-is-a-folder",
        2,
        lambda d: [*RUN, "--out", str(d / "o"), "--junit", str(d / "junit.xml")],
        2,
        ("report.json", "is a folder", "--out"),
        folders=("o/report.json",),
    ),
    Case(
        "scene-named-dotdot",
        2,
        lambda d: named_scene(d, ".."),
        2,
        ("'..'", "cannot name output files", "letters, digits"),
    ),
    Case(
        "scene-name-with-a-newline",
        2,
        lambda d: named_scene(d, "a\nb"),
        2,
        ("'a\\nb'", "cannot name output files"),
    ),
    Case(
        "out-with-a-newline",
        2,
        lambda d: [*RUN, "--out", str(d / "a\nb")],
        2,
        ("control characters", "--out"),
    ),
    Case(
        "junit-name-too-long",
        2,
        lambda d: [*RUN, "--out", str(d / "o"), "--junit", str(d / ("j" * 260 + ".xml"))],
        2,
        ("bytes", "more than the file system allows"),
    ),
    Case(
        "out-path-too-long",
        2,
        lambda d: [*RUN, "--out", str(d.joinpath(*["d" * 200] * 21))],
        2,
        ("path of", "more than the file system allows"),
    ),
    Case(
        "junit-is-the-report",
        2,
        lambda d: [*RUN, "--out", str(d / "o"), "--junit", str(d / "o" / "report.json")],
        2,
        ("is where the command writes", "report.json"),
    ),
    Case(
        "campaign-json-is-a-folder",
        2,
        lambda d: [*CAMPAIGN, "--runs", "1", "--out", str(d / "o")],
        2,
        ("campaign.json", "is a folder"),
        folders=("o/campaign.json",),
    ),
    # 3 -- signals other than SIGINT
    Case(
        "sigterm-validate",
        3,
        lambda d: [*LONG, "--out", str(d / "o")],
        143,
        ("terminated (SIGTERM)", "nothing was written"),
        process={"signal": signal.SIGTERM},
    ),
    Case(
        "sighup-validate",
        3,
        lambda d: [*LONG, "--out", str(d / "o")],
        129,
        ("hung up (SIGHUP)", "nothing was written"),
        process={"signal": signal.SIGHUP},
    ),
    Case(
        "sigterm-campaign",
        3,
        lambda d: [*CAMPAIGN, "--runs", "200", "--workers", "2", "--out", str(d / "o")],
        143,
        ("terminated (SIGTERM)", "campaign.partial.json"),
        process={"signal": signal.SIGTERM, "progress": True},
        check=partial_kept,
    ),
    Case(
        "stale-stage-of-a-dead-process",
        3,
        lambda d: [*RUN, "--out", str(d / "o")],
        "run",
        (),
        lines=0,
        completes=True,
        setup=stale_stages,
        check=stale_stage_removed,
    ),
    Case(
        "sigkill-campaign-takes-its-workers",
        3,
        lambda d: [*CAMPAIGN, "--runs", "200", "--workers", "2", "--out", str(d / "o")],
        -9,
        (),
        lines=0,
        process={"signal": signal.SIGKILL, "progress": True},
        check=workers_gone,
    ),
    # 4 -- streams and encodings
    Case(
        "stdout-a-closed-pipe",
        4,
        lambda d: [*RUN, "--out", str(d / "o")],
        "run",
        (),
        lines=0,
        completes=True,
        process={"stdout": "closed"},
    ),
    Case(
        "stdout-piped-to-head-1",
        4,
        lambda d: [*RUN, "--out", str(d / "o")],
        "run",
        (),
        lines=0,
        completes=True,
        process={"stdout": "head"},
    ),
    Case(
        "stdout-on-a-full-device",
        4,
        lambda d: [*RUN, "--out", str(d / "o")],
        "run",
        ("standard output", "No space left on device"),
        completes=True,
        process={"stdout": "/dev/full"},
    ),
    Case(
        "ascii-stdout",
        4,
        lambda d: [*RUN, "--out", str(d / "o")],
        "run",
        (),
        lines=0,
        completes=True,
        process={"env": {"PYTHONIOENCODING": "ascii"}},
        check=ascii_summary,
    ),
    Case(
        "cp1252-stdout",
        4,
        lambda d: [*RUN, "--out", str(d / "o")],
        "run",
        (),
        lines=0,
        completes=True,
        process={"env": {"PYTHONIOENCODING": "cp1252"}},
        check=cp1252_summary,
    ),
    Case(
        "ascii-error-line",
        4,
        ["--scene", "paper", "--wind", "turbulence=9"],
        2,
        ("give a whole number 0-7",),
        process={"env": {"PYTHONIOENCODING": "ascii"}},
    ),
    # 5 -- coordinate systems that lie
    Case(
        "web-mercator-dem",
        5,
        lambda d: [*dem_scene(d, "EPSG:3857", mercator(-84.0, 36.0), 30.0), "--describe"],
        0,
        (),
        lines=0,
        check=ground_metres,
    ),
    Case(
        "lonlat-crs-with-utm-numbers",
        5,
        lambda d: [*dem_scene(d, "EPSG:4326", (500000.0, 4000000.0), 30.0), "--describe"],
        2,
        ("impossible", "EPSG:4326", "georeference"),
    ),
    Case(
        "utm-far-outside-its-domain",
        5,
        lambda d: [*dem_scene(d, "EPSG:32616", (1e12, 1e12), 30.0), "--describe"],
        2,
        ("cannot be placed", "EPSG:32616", "georeference"),
    ),
    # 6 -- resources
    Case(
        "workers-999-for-one-run",
        6,
        lambda d: [*CAMPAIGN, "--runs", "1", "--workers", "999", "--out", str(d / "o")],
        0,
        ("--workers 999", "more than the", "using 1 process"),
        completes=True,
        check=one_process,
    ),
    Case(
        "dem-over-the-node-budget",
        6,
        lambda d: [
            *dem_scene(d, "EPSG:32616", (500000.0, 4000150.0), 1.0, n=150, goal=100.0),
            "--describe",
        ],
        0,
        (),
        lines=0,
        setup=small_node_budget,
        check=decimated,
    ),
    Case(
        "window-of-a-big-dem-that-fits",
        6,
        lambda d: [
            *dem_scene(
                d,
                "EPSG:32616",
                (500000.0, 4000150.0),
                1.0,
                n=150,
                goal=30.0,
                window="window = [0, 0, 40, 40]",
            ),
            "--describe",
        ],
        0,
        (),
        lines=0,
        setup=small_node_budget,
        check=full_resolution,
    ),
]


# ------------------------------------------------------------------ running a case
@dataclass
class Result:
    code: int
    out: str
    err: str
    children: list = field(default_factory=list)
    note: dict | None = None


def children_of(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        kids += [int(k) for k in (task / "children").read_text().split()]
    return kids


def wait_until_working(proc, d: Path, progress: bool) -> None:
    """Until the process has its staging folder (or, for a campaign, a finished run)."""
    stage = d / "o" / f".validate-{proc.pid}"
    target = stage / "progress" if progress else stage
    deadline = time.monotonic() + 120  # a safety net, not a measurement
    while not target.exists():
        assert proc.poll() is None, "the process ended before it was signalled"
        assert time.monotonic() < deadline, "the process never started working"
        time.sleep(0.05)


def run_process(case: Case, argv: list[str], d: Path) -> Result:
    env = {**os.environ, "PYTHONPATH": str(ROOT), **case.process.get("env", {})}
    cmd = [sys.executable, "-m", "validation.cli", *argv]
    how = case.process.get("stdout")
    if how == "closed":  # a pipe whose reader is gone before anything is written
        r, w = os.pipe()
        os.close(r)
        proc = subprocess.run(cmd, stdout=w, stderr=subprocess.PIPE, env=env, cwd=d, timeout=300)
        os.close(w)
        return Result(proc.returncode, "", proc.stderr.decode())
    if how == "head":  # validate … | head -1, output unbuffered so that lines come one by one
        env["PYTHONUNBUFFERED"] = "1"
        v = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=d)
        head = subprocess.Popen(["head", "-1"], stdin=v.stdout, stdout=subprocess.PIPE)
        v.stdout.close()
        first, _ = head.communicate(timeout=300)
        err = v.stderr.read().decode()
        v.wait(timeout=300)
        assert first.decode().startswith("scene ")
        return Result(v.returncode, first.decode(), err)
    if how == "/dev/full":
        with open("/dev/full", "w") as full:
            proc = subprocess.run(cmd, stdout=full, stderr=subprocess.PIPE, env=env, cwd=d)
        return Result(proc.returncode, "", proc.stderr.decode())
    if "signal" in case.process:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=d)
        wait_until_working(proc, d, case.process.get("progress", False))
        kids = children_of(proc.pid)
        os.kill(proc.pid, case.process["signal"])
        # the pipes close when the process and its workers are gone: no orphan holds them
        out, err = proc.communicate(timeout=120)
        return Result(proc.returncode, out.decode(), err.decode(), kids)
    enc = case.process.get("env", {}).get("PYTHONIOENCODING", "utf-8")
    proc = subprocess.run(cmd, capture_output=True, env=env, cwd=d, timeout=300)
    return Result(proc.returncode, proc.stdout.decode(enc), proc.stderr.decode(enc))


@pytest.mark.parametrize("case", CASES, ids=[f"{c.klass}-{c.id}" for c in CASES])
def test_hostile(case: Case, tmp_path, capsys, monkeypatch):
    d = tmp_path
    for f in case.folders:
        (d / f).mkdir(parents=True)
    note = case.setup(d, monkeypatch) if case.setup is not None else None
    argv = case.argv(d) if callable(case.argv) else list(case.argv)
    if case.process:
        result = run_process(case, argv, d)
    else:
        monkeypatch.chdir(d)
        code = cli.main(argv)
        cap = capsys.readouterr()
        result = Result(code, cap.out, cap.err)
    result.note = note
    err_lines = result.err.splitlines()
    assert "Traceback" not in result.err and "Exception ignored" not in result.err, result.err
    assert len(err_lines) == case.lines, result.err
    for w in case.words:
        assert w in result.err, (w, result.err)
    out = d / "o"
    if case.completes:
        if (out / "report.json").exists():
            report = json.loads((out / "report.json").read_text())
            assert result.code == report["exit_code"] in (0, 1)
        else:
            assert result.code == case.code and (out / "campaign.json").exists()
    else:
        assert result.code == case.code, (result.code, result.err)
        left = [p for pat in FINISHED for p in d.rglob(pat) if p.is_file()]
        assert not left, f"looks finished: {left}"
    assert not list(d.rglob(f".validate-{os.getpid()}")), "this process's stage was left"
    for stage in d.rglob(".validate-*"):
        assert case.id == "stale-stage-of-a-dead-process" or case.id.startswith("sigkill"), stage
    if case.check is not None:
        case.check(d, result)


def test_the_table_covers_every_class_with_a_case_of_its_own():
    by_class = {k: [c.id for c in CASES if c.klass == k] for k in (2, 3, 4, 5, 6)}
    assert all(len(ids) >= 3 for ids in by_class.values()), by_class


# ------------------------------------------------------------------ all or nothing under a signal
RACE = ["--scene", "paper", "--pop", "10", "--iterations", "5", "--nodes", "8", "--replan", "0"]


def digests(folder: Path) -> dict[str, bytes]:
    import hashlib

    if not folder.is_dir():
        return {}
    return {
        p.name: hashlib.sha256(p.read_bytes()).digest() for p in folder.iterdir() if p.is_file()
    }


@pytest.mark.parametrize(
    ("sig", "earlier"), [(signal.SIGTERM, True), (signal.SIGINT, True), (signal.SIGHUP, False)]
)
def test_a_signal_as_the_outputs_are_moved_leaves_one_complete_run(tmp_path, sig, earlier):
    """The signal is sent as soon as the staged report.json appears, when the outputs are about
    to be moved into place: the folder then holds the earlier run whole (or nothing, if there was
    none) or this run whole, never a mixture, and the run says which."""
    out = tmp_path / "o"
    if earlier:
        assert cli.main([*RACE, "--seed", "1", "--quiet", "--out", str(out)]) in (0, 1)
    before = digests(out)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [
        sys.executable,
        "-m",
        "validation.cli",
        *RACE,
        "--seed",
        "2",
        "--quiet",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    staged = out / f".validate-{proc.pid}" / "report.json"
    while proc.poll() is None:
        if staged.exists():
            proc.send_signal(sig)
            break
        time.sleep(0.001)
    err = proc.communicate(timeout=300)[1].decode()
    after = digests(out)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert not list(out.glob(".validate-*")), "the staging folder was left"
    seed = json.loads((out / "report.json").read_text())["seed"] if "report.json" in after else None
    if seed == 2:  # this run, whole: nothing of the earlier one is left beside it
        assert sorted(after) == ["flight.npz", "paper.rrd", "report.json"]
        assert not any(before.get(n) == d for n, d in after.items()), "an earlier run's file"
        assert proc.returncode in (0, 1, 128 + sig, -sig), (proc.returncode, err)
        assert proc.returncode != 128 + sig or "after its outputs were written" in err, err
    else:  # the earlier run, whole, or nothing
        assert after == before, "the earlier run's files were changed"
        assert proc.returncode == 128 + sig and "nothing was written" in err, (proc.returncode, err)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_signal_whose_exception_a_finaliser_swallowed_is_still_raised():
    from validation.process import Interrupted, raise_if_signalled, signals_raise

    class Finaliser:
        def __del__(self):  # as a recording stream's, closed while the signal comes
            os.kill(os.getpid(), signal.SIGTERM)

    with signals_raise():
        f = Finaliser()
        del f  # the Interrupted raised in __del__ is only printed by Python
        with pytest.raises(Interrupted) as got:
            raise_if_signalled()
    assert got.value.signum == signal.SIGTERM
    raise_if_signalled()  # outside the command nothing is pending


def test_a_signal_in_the_deferred_section_comes_after_all_of_it():
    from validation.process import Interrupted, deferred_signals, signals_raise

    done = []
    with signals_raise(), pytest.raises(Interrupted) as got:
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGHUP)
            done.append("after the signal")
    assert done == ["after the signal"] and got.value.signum == signal.SIGHUP
