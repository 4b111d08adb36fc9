"""A second signal that comes while the first one's clean-up runs (Ctrl-C pressed twice, a CI
runner that signals the process group and then the process) is noted, not raised: the clean-up
runs to its end and the command exits 128 + the first signal's number, never 1 (validation.process)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from validation.process import Interrupted, deferred_signals, signals_raise

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
RUN = ["--scene", "paper", "--pop", "10", "--iterations", "5", "--nodes", "8", "--replan", "0"]
posix = pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")


@posix
def test_a_signal_during_the_clean_up_of_the_first_is_noted_not_raised():
    cleaned = []
    with signals_raise():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # not reached: the handler raises at once
        except Interrupted as exc:
            first = exc.signum
            os.kill(os.getpid(), signal.SIGINT)  # the clean-up goes on
            os.kill(os.getpid(), signal.SIGTERM)
            with deferred_signals():  # nor does the move phase raise the second
                os.kill(os.getpid(), signal.SIGHUP)
            cleaned.append("done")
    assert first == signal.SIGINT and cleaned == ["done"]


@posix
def test_the_next_command_raises_its_first_signal_again():
    for _ in range(2):
        with signals_raise(), pytest.raises(Interrupted) as got:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        assert got.value.signum == signal.SIGTERM


@posix
def test_a_signal_while_the_pool_forks_is_the_first_and_the_next_is_noted():
    from validation.campaign.forking import signals_noted

    with signals_raise():
        with pytest.raises(Interrupted):
            with signals_noted():
                os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)  # noted only: the first is being handled
        with signals_noted():
            os.kill(os.getpid(), signal.SIGINT)


def _wait_for(proc, path: Path) -> None:
    while proc.poll() is None and not path.exists():
        time.sleep(0.001)
    assert proc.poll() is None, proc.communicate()


def _twice(proc, sig) -> str:
    proc.send_signal(sig)
    time.sleep(0.002)  # a few ms apart, as Ctrl-C twice or a runner's two signals
    proc.send_signal(sig)
    err = proc.communicate(timeout=300)[1].decode()
    assert "Traceback" not in err and "Exception ignored" not in err, err
    return err


@posix
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_validate_signalled_twice_exits_128_plus_n_and_leaves_no_staging_folder(tmp_path, sig):
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "validation.cli", *RUN, "--quiet", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV)
    _wait_for(proc, out / f".validate-{proc.pid}")
    err = _twice(proc, sig)
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    assert len(err.splitlines()) == 1 and "nothing was written" in err, err
    assert list(out.iterdir()) == [], "the staging folder was left"


@posix
def test_a_campaign_signalled_twice_keeps_its_finished_runs(tmp_path):
    out = tmp_path / "c"
    cmd = [sys.executable, "-m", "validation.cli", "campaign", "--scene", "paper"]
    cmd += ["--algorithms", "psoba,ba", "--pop", "10", "--iterations", "3", "--nodes", "8"]
    cmd += ["--runs", "20", "--workers", "1", "--no-fly", "--quiet", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV)
    _wait_for(proc, out / f".validate-{proc.pid}" / "progress")  # a run has finished
    err = _twice(proc, signal.SIGINT)
    assert proc.returncode == 130, (proc.returncode, err)
    assert "the finished runs are in" in err, err
    assert sorted(p.name for p in out.iterdir()) == [
        "campaign.partial.csv",
        "campaign.partial.json",
    ]
    partial = json.loads((out / "campaign.partial.json").read_text())
    assert partial["interrupted"] is True and len(partial["rows"]) >= 1


def test_a_signal_while_the_staging_folder_is_made_leaves_none(tmp_path, monkeypatch):
    from validation.files import staging

    real = Path.unlink

    def unlink(self, *a, **k):
        if self.name == ".probe":  # the signal comes as the folder is checked writable
            raise Interrupted(signal.SIGINT)
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "unlink", unlink)
    with pytest.raises(Interrupted):
        staging(tmp_path / "o")
    assert list((tmp_path / "o").iterdir()) == []
