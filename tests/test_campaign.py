"""Campaigns: seeded and paired, local pool and Dask, failures recorded, gates, bad input."""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from validation import cli
from validation.campaign import CampaignSpec, execute, make_executor, run_campaign
from validation.campaign.outputs import best_at_evaluations
from validation.campaign.stats import hodges_lehmann, holm, signed_rank_cdf, summarise

SMALL = ["--pop", "10", "--iterations", "3", "--nodes", "10"]


def test_plan_only_campaign_on_a_local_pool(tmp_path, capsys):
    out = tmp_path / "c"
    code = cli.main(
        [
            "campaign",
            "--scene",
            "paper",
            "--runs",
            "3",
            "--workers",
            "2",
            "--no-fly",
            "--out",
            str(out),
            *SMALL,
        ]
    )
    assert code == 0
    data = json.loads((out / "campaign.json").read_text())
    rows = data["rows"]
    assert len(rows) == 12 and all(r["status"] == "ok" for r in rows)
    # the same three seeds for every algorithm: paired comparisons
    by_alg = {
        a: sorted(r["seed"] for r in rows if r["algorithm"] == a)
        for a in ("ba", "deba", "pso", "psoba")
    }
    assert len({tuple(v) for v in by_alg.values()}) == 1 and sorted(data["seeds"]) == by_alg["ba"]
    assert set(data["summary"]["algorithms"]) == {"ba", "deba", "pso", "psoba"}
    csv = (out / "campaign.csv").read_text().splitlines()
    assert len(csv) == 13 and csv[0].startswith("scene,algorithm,run,seed,status")
    for png in ("convergence.png", "fitness.png", "clearance.png", "convergence_evaluations.png"):
        assert (out / png).stat().st_size > 1000
    printed = capsys.readouterr().out
    assert "paired Wilcoxon" in printed and "paper: length fitness" in printed
    assert "Holm p = " in printed and "Hodges–Lehmann" in printed and "3 iterations" in printed
    tests = data["summary"]["tests"]
    assert data["summary"]["holm_family"] == sum("p_value" in t for t in tests)
    assert all(t["p_holm"] >= t["p_value"] for t in tests if "p_value" in t)
    assert set(data["summary"]["gaps"]) == {"ba", "deba", "pso"}
    assert data["spec"]["budget"] == "iterations" and data["spec"]["evaluations"] is None


def test_an_evaluation_budget_gives_every_algorithm_the_same_cost_at_most(tmp_path):
    spec = CampaignSpec(
        "paper",
        ("ba", "deba", "psoba"),
        runs=2,
        fly=False,
        pop=10,
        iterations=4,
        nodes=8,
        budget="evaluations",
    )
    assert spec.evaluations == 50 and spec.describe_budget() == "50 evaluations (equal cost)"
    ex, close = make_executor(1)
    try:
        res = run_campaign(spec, ex, "1")
    finally:
        close()
    for r in res.rows:
        assert r["status"] == "ok" and r["nfev"] <= 50 and r["nfev_history"][-1] == r["nfev"]
        assert len(r["nfev_history"]) == len(r["history"]) == r["iterations"] + 1
    ba = [r for r in res.rows if r["algorithm"] == "ba"]
    deba = [r for r in res.rows if r["algorithm"] == "deba"]
    assert all(r["nfev"] == 50 and r["iterations"] == 4 for r in ba)  # 10 + 4 × 10
    assert all(r["nfev"] == 50 and r["iterations"] == 2 for r in deba)  # 10 + 2 × 20
    assert res.summary["algorithms"]["ba"]["mean_iterations"] == 4


def test_best_at_evaluations_is_the_best_so_far_once_k_paths_were_evaluated():
    rows = [{"nfev_history": [10, 30, 50], "history": [3.0, 2.0, 1.5]}]
    grid = np.array([5, 10, 29, 30, 49, 50, 51])
    np.testing.assert_array_equal(
        best_at_evaluations(rows, grid)[0], [np.nan, 3.0, 3.0, 2.0, 2.0, 1.5, np.nan]
    )


def test_holm_against_a_hand_computed_example():
    # sorted: 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 = 0.04 → max(0.06, 0.04)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    assert holm([]) == []


def test_signed_rank_null_distribution_is_exact():
    n = 6
    sums = [
        sum(k + 1 for k in range(n) if mask >> k & 1) for mask in range(2**n)
    ]  # every sign pattern of the ranks 1…6
    counts = np.bincount(sums, minlength=n * (n + 1) // 2 + 1)
    np.testing.assert_allclose(signed_rank_cdf(n), np.cumsum(counts) / 2**n)


def test_hodges_lehmann_estimate_and_interval():
    # Walsh averages of 1, 2, 3: 1, 1.5, 2, 2, 2.5, 3 → median 2; three pairs cannot give 95 %
    hl = hodges_lehmann([1.0, 2.0, 3.0])
    assert hl["estimate"] == 2.0 and hl["low"] == -math.inf and hl["high"] == math.inf
    # a constant shift is found exactly, with a degenerate interval
    hl = hodges_lehmann(np.full(20, -0.3))
    assert hl["estimate"] == hl["low"] == hl["high"] == pytest.approx(-0.3)
    # n = 10: P(T ≤ 8) = 0.0244 ≤ 0.025 < P(T ≤ 9): C = 9, the 9th and 47th Walsh averages
    d = np.array([0.9, -0.4, 1.3, 2.2, 0.1, 0.7, 1.8, -0.2, 1.1, 0.5])
    i, j = np.triu_indices(10)
    walsh = np.sort((d[i] + d[j]) / 2)
    hl = hodges_lehmann(d)
    assert (hl["low"], hl["high"]) == (walsh[8], walsh[46])
    assert (
        hl["confidence"] == pytest.approx(1 - 2 * signed_rank_cdf(10)[8])
        and hl["confidence"] > 0.95
    )


def test_hodges_lehmann_interval_covers_a_known_shift_about_95_percent_of_the_time():
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(400):
        hl = hodges_lehmann(0.25 + rng.standard_t(3, 25))  # a heavy-tailed paired difference
        hits += hl["low"] <= 0.25 <= hl["high"]
    assert 0.92 <= hits / 400 <= 0.99


def test_the_summary_gives_psoba_gaps_with_paired_intervals():
    rng = np.random.default_rng(1)
    rows = []
    for k in range(30):
        base = 1.0 + rng.exponential(0.3)
        for a, c in (("ba", base), ("psoba", base - 0.05 + 0.01 * rng.standard_normal())):
            rows.append({"algorithm": a, "seed": k, "status": "ok", "cost": c, "plan_time_s": 1.0})
    s = summarise(rows, ("ba", "psoba"))
    g = s["gaps"]["ba"]
    assert g["pairs"] == 30 and g["hl_low"] <= -0.05 <= g["hl_high"] < 0
    assert g["hl_ratio_high"] < 0 and g["mean_gap_percent"] > 0
    (t,) = s["tests"]
    assert t["hl_low"] <= 0.05 <= t["hl_high"]  # BA − PSOBA
    assert t["p_holm"] == t["p_value"] and s["holm_family"] == 1


def test_same_seed_same_campaign(tmp_path):
    spec = CampaignSpec("paper", ("ba", "psoba"), runs=2, fly=False, pop=10, iterations=3, nodes=10)
    ex, close = make_executor(1)
    try:
        a = run_campaign(spec, ex, "1")
        b = run_campaign(spec, ex, "1")
    finally:
        close()
    assert [r["cost"] for r in a.rows] == [r["cost"] for r in b.rows]


def test_plan_and_fly_campaign_judges_every_feasible_plan(tmp_path, capsys):
    gates = tmp_path / "g.toml"
    gates.write_text(
        '[campaign]\n"psoba.flyable_rate" = { min = 1.01 }\n"*.failure_rate" = { max = 0.0 }\n'
    )
    out = tmp_path / "c"
    out.mkdir()  # an earlier interrupted campaign's files, and an earlier recording
    for name in ("campaign.partial.json", "campaign.partial.csv", "campaign.rrd"):
        (out / name).write_text("earlier\n")
    code = cli.main(
        [
            "campaign",
            "--scene",
            "paper",
            "--algorithms",
            "psoba",
            "--runs",
            "4",
            "--workers",
            "2",
            "--out",
            str(out),
            "--gates",
            str(gates),
            "--pop",
            "20",
            "--iterations",
            "5",
        ]
    )
    assert code == 1  # no flyable rate reaches 1.01
    data = json.loads((out / "campaign.json").read_text())
    rows = data["rows"]
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    feasible = [r for r in rows if r["feasible"]]
    assert len(feasible) > len(rows) / 2  # infeasible plans are a minority
    for r in feasible:  # flown and judged
        assert r["exit_status"] != "not flown" and r["flight_time_s"] > 0
        assert math.isfinite(r["max_cross_track_m"]) and math.isfinite(r["max_tilt_deg"])
        assert r["flyable"] is (r["failed_checks"] == "")
    for r in rows:
        if not r["feasible"]:  # not flown, not flyable, and it says why
            assert r["exit_status"] == "not flown" and r["flyable"] is False
            assert "plan feasible" in r["failed_checks"].split(";") and r["plan_message"]
    s = data["summary"]["algorithms"]["psoba"]
    assert s["feasible_rate"] == pytest.approx(len(feasible) / len(rows))
    assert s["flyable_rate"] == pytest.approx(sum(r["flyable"] for r in rows) / len(rows))
    (bound,) = [g for g in data["gates"] if g["name"].startswith("gate psoba.flyable_rate")]
    assert not bound["passed"] and bound["value"] == pytest.approx(s["flyable_rate"])
    assert all(g["passed"] for g in data["gates"] if "failure_rate" in g["name"])
    assert "FAIL gate psoba.flyable_rate" in capsys.readouterr().out
    left = {"campaign.partial.json", "campaign.partial.csv", "campaign.rrd"} & {
        p.name for p in out.iterdir()
    }
    assert not left, "an earlier campaign's files are left beside this one"
    with open(out / "campaign.csv", newline="") as f:  # the chosen plan's figures per row too
        table = list(csv.DictReader(f))
    chosen = ("chosen_cost", "chosen_length_m", "plan_time_total_s", "nfev_total")
    for r, t in zip(rows, table, strict=True):
        for k in chosen:
            assert float(t[k]) == pytest.approx(r[k]), k


def test_a_failing_run_is_recorded_and_the_campaign_goes_on():
    spec = CampaignSpec("paper", ("ba",), runs=2, fly=False, pop=10, iterations=2, nodes=8)
    tasks = spec.tasks()
    tasks.append({**tasks[0], "algorithm": "nope", "run": 99})
    ex, close = make_executor(2)
    try:
        rows, interrupted = execute(tasks, ex)
    finally:
        close()
    assert not interrupted and len(rows) == 3
    bad = [r for r in rows if r["status"] == "failed"]
    assert len(bad) == 1 and "unknown algorithm 'nope'" in bad[0]["error"]
    assert sum(r["status"] == "ok" for r in rows) == 2


def test_a_worker_that_dies_fails_its_runs_not_the_campaign():
    from concurrent.futures import Executor, Future
    from concurrent.futures.process import BrokenProcessPool

    from validation.campaign import run_one

    class DyingPool(Executor):
        """Runs tasks in process; the worker of run 1 'dies' (its future fails as a pool's would)."""

        def submit(self, fn, task):
            f = Future()
            if task["run"] == 1:
                f.set_exception(BrokenProcessPool("A child process terminated abruptly"))
            else:
                f.set_result(fn(task))
            return f

    spec = CampaignSpec("paper", ("ba",), runs=3, fly=False, pop=10, iterations=2, nodes=8)
    rows, interrupted = execute(spec.tasks(), DyingPool())
    assert not interrupted and [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "worker lost: BrokenProcessPool" in rows[1]["error"]
    assert rows[0]["cost"] == run_one(spec.tasks()[0])["cost"]  # the finished rows are kept intact


def _dask_campaign(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        out = tmp_path / "dask"
        code = cli.main(
            [
                "campaign",
                "--scene",
                "paper",
                "--runs",
                "2",
                "--no-fly",
                "--scheduler",
                cluster.scheduler_address,
                "--out",
                str(out),
                "--quiet",
                *SMALL,
            ]
        )
    return code, json.loads((out / "campaign.json").read_text())


def test_the_dask_path_on_a_local_cluster(tmp_path):
    code, data = _dask_campaign(tmp_path)
    assert code == 0 and data["executor"].startswith("dask tcp://")
    assert len(data["rows"]) == 8 and all(r["status"] == "ok" for r in data["rows"])
    # a Dask run gives the same figures as a local one
    local = CampaignSpec(
        "paper", ("ba", "deba", "pso", "psoba"), runs=2, fly=False, pop=10, iterations=3, nodes=10,
        constraints="hard",  # the command's default
    )  # fmt: skip
    ex, close = make_executor(1)
    try:
        res = run_campaign(local, ex, "1")
    finally:
        close()
    assert [r["cost"] for r in res.rows] == [r["cost"] for r in data["rows"]]


def test_a_scheduler_that_does_not_answer_is_a_clear_error_not_a_hang(tmp_path):
    # The connect timeout is 7 s; the bound only tells a hang apart from that wait (no speed claim).
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "validation.cli",
            "campaign",
            "--scene",
            "paper",
            "--runs",
            "2",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.count("\n") == 1
        and "did not answer" in proc.stderr
        and "Traceback" not in proc.stderr
    )


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--runs", "0"], "at least one run"),
        (["--algorithms", "ba,ga"], "unknown algorithm 'ga'"),
        (["--algorithms", "ba,ba"], "named twice"),
        (["--workers", "0"], "at least 1"),
        (["--workers", "2", "--scheduler", "tcp://x:1"], "not allowed with argument"),
        (["--evaluations", "5000"], "--evaluations needs --budget evaluations"),
        (["--budget", "evaluations", "--evaluations", "50"], "max_evaluations = 50"),
        (["--budget", "seconds"], "invalid choice: 'seconds'"),
    ],
)
def test_bad_campaign_input(tmp_path, capsys, argv, fragment):
    assert cli.main(["campaign", "--scene", "paper", "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err


def test_ctrl_c_keeps_the_finished_rows_as_partial_files(tmp_path, monkeypatch, capsys):
    from concurrent.futures import Executor, Future

    from validation import campaign
    from validation.campaign import run_one

    class InterruptedPool(Executor):
        """Finishes runs 0 and 1; the user presses Ctrl-C while run 2 is waited for."""

        def submit(self, fn, task):
            f = Future()
            if task["run"] >= 2:
                f.set_exception(KeyboardInterrupt())
            else:
                f.set_result(fn(task))
            return f

    monkeypatch.setattr(
        campaign, "make_executor", lambda workers, scheduler: (InterruptedPool(), lambda: None)
    )
    out = tmp_path / "c"
    code = cli.main(
        [
            "campaign",
            "--scene",
            "paper",
            "--algorithms",
            "ba",
            "--runs",
            "4",
            "--no-fly",
            "--out",
            str(out),
            *SMALL,
        ]
    )
    assert code == 130 and "interrupted" in capsys.readouterr().err
    assert not (out / "campaign.json").exists() and not (out / "campaign.csv").exists()
    partial = json.loads((out / "campaign.partial.json").read_text())
    assert partial["interrupted"] is True
    assert sorted(r["run"] for r in partial["rows"]) == [0, 1]
    assert (
        partial["rows"][0]["cost"]
        == run_one(
            CampaignSpec(
                "paper",
                ("ba",),
                runs=4,
                fly=False,
                pop=10,
                iterations=3,
                nodes=10,
                constraints="hard",  # the command's default
            ).tasks()[0]
        )["cost"]
    )


class _InterruptedPool:
    """Finishes the runs below ``finish``; Ctrl-C comes while the next one is waited for."""

    def __init__(self, finish: int) -> None:
        self.finish = finish

    def __call__(self, workers, scheduler):
        from concurrent.futures import Executor, Future

        finish = self.finish

        class Pool(Executor):
            def submit(self, fn, task):
                f = Future()
                if task["run"] >= finish:
                    f.set_exception(KeyboardInterrupt())
                else:
                    f.set_result(fn(task))
                return f

        return Pool(), lambda: None


def test_an_interrupted_campaign_is_no_baseline_and_compare_counts_its_runs(
    tmp_path, monkeypatch, capsys
):
    from validation import campaign

    base = ["campaign", "--scene", "paper", "--algorithms", "ba", "--runs", "3", "--no-fly"]
    base += ["--quiet", "--workers", "1", *SMALL]
    done, part = tmp_path / "done", tmp_path / "part"
    assert cli.main([*base, "--out", str(done)]) == 0
    with monkeypatch.context() as m:
        m.setattr(campaign, "make_executor", _InterruptedPool(1))
        assert cli.main([*base, "--out", str(part)]) == 130
    partial = part / "campaign.partial.json"
    assert json.loads(partial.read_text())["interrupted"] is True
    capsys.readouterr()
    gates = tmp_path / "g.toml"
    gates.write_text('[baseline]\n"*.mean_cost" = { rel = 10 }\n')
    code = cli.main([*base, "--out", str(tmp_path / "new"), "--gates", str(gates),
                     "--baseline", str(partial)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and str(partial) in err and "interrupted" in err, err
    assert "2 of its 3 runs not finished" in err
    assert not (tmp_path / "new").exists()
    for a, b in ((done, partial), (done, part)):  # the file, or the folder that holds it
        code = cli.main(["compare", str(a), str(b), "--gates", str(gates)])
        out, err = capsys.readouterr()
        assert err.count("\n") == 1 and "B (" in err and "interrupted campaign" in err, err
        assert "1 of its 3 runs finished" in err
        (line,) = [x.strip() for x in out.splitlines() if "runs not finished" in x]
        assert line.split()[3:5] == ["0", "2"] and "WORSE" in line, line
        assert code == 1  # more runs not finished in B than in A
    code = cli.main(["compare", str(partial), str(done)])
    assert code == 0 and "A (" in capsys.readouterr().err  # fewer in B: better, said
