"""Dispersed flights: draws reproducible and true to their distributions, the robustness block,
the replay of one flight, robustness gates, the recording, campaigns, bad input, Ctrl-C."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from flightsim.parts import scene_loadout
from flightsim.trajectory import SpeedLimits, timed_reference
from flightsim.vehicles import Loadout, vehicle_spec
from psoba.scene import Wind, load_scene
from validation import cli
from validation.dispersions import (
    CALM_MEAN_MPS,
    DIRECTION_KAPPA,
    GNSS_MIX,
    SOC_SPREAD,
    WEIBULL_SHAPE,
    Dispersion,
    circular_sd_deg,
    flight_seed,
    robustness,
)
from validation.dispersions_stats import check_margins, conditions_words, percentiles
from validation.recording_dispersions import spread

ROOT = Path(__file__).resolve().parent.parent
SMALL = ["--pop", "10", "--iterations", "3", "--nodes", "10"]
M300 = Loadout(vehicle_spec("m300class"), payload_kg=1.0, battery_soc=1.0)
DRAWS = 4000


def draws(d: Dispersion, n: int = DRAWS):
    return [d.draw(k) for k in range(n)]


def speeds(cs) -> np.ndarray:
    return np.array([math.hypot(*c.wind.steady_mps[:2]) for c in cs])


def bearings(cs) -> np.ndarray:
    """Where each drawn wind blows from, radians clockwise from north."""
    return np.array([math.atan2(-c.wind.steady_mps[0], -c.wind.steady_mps[1]) for c in cs])


# ------------------------------------------------------------------ the draws (no flights)
def test_draws_are_reproducible_from_the_run_seed_and_the_flight_index():
    d = Dispersion.around(Wind((6.0, -2.0, 0.0), 3, 8.0), M300, "standard", seed=7)
    assert d.draw(3) == Dispersion.around(d.wind, M300, "standard", seed=7).draw(3)
    assert d.draw(3) != d.draw(4)
    assert d.draw(3) != Dispersion.around(d.wind, M300, "standard", seed=8).draw(3)
    # flight k's seed is SeedSequence(seed).spawn(N)[k], whatever N is
    for n in (5, 9):
        child = np.random.SeedSequence(7).spawn(n)[3]
        assert flight_seed(7, 3) == int(child.generate_state(1)[0]) == d.draw(3).seed
    # the seeds of the turbulence and the sensors are drawn, and differ between flights
    cs = draws(d, 50)
    assert len({c.turbulence_seed for c in cs}) == 50 and len({c.sensor_seed for c in cs}) == 50


def test_the_mean_wind_speed_is_weibull_with_the_nominal_mean():
    d = Dispersion.around(Wind((8.0, 6.0, 0.0)), M300, "standard", seed=1)
    s = speeds(draws(d))
    assert d.nominal_speed_mps == pytest.approx(10.0)
    se = s.std(ddof=1) / math.sqrt(len(s))
    assert abs(s.mean() - 10.0) < 4 * se
    # the whole distribution, not only its mean: Weibull of shape 2 and the stated scale
    ks = stats.kstest(s, stats.weibull_min(WEIBULL_SHAPE, scale=d.weibull_scale_mps).cdf)
    assert ks.pvalue > 1e-3
    assert d.weibull_scale_mps == pytest.approx(10.0 / math.gamma(1.5))


def test_the_direction_spreads_around_the_nominal_by_von_mises():
    d = Dispersion.around(Wind((8.0, 6.0, 0.0)), M300, "standard", seed=2)
    b = bearings(draws(d))
    nominal = math.atan2(-8.0, -6.0)  # the wind comes from the south-west
    assert math.degrees(nominal) % 360 == pytest.approx(d.nominal_from_deg)
    dev = np.angle(np.exp(1j * (b - nominal)))
    r = abs(np.mean(np.exp(1j * dev)))
    assert abs(math.degrees(np.angle(np.mean(np.exp(1j * dev))))) < 2.0
    assert math.degrees(math.sqrt(-2 * math.log(r))) == pytest.approx(
        circular_sd_deg(DIRECTION_KAPPA), abs=1.5
    )
    ks = stats.kstest(dev, stats.vonmises(DIRECTION_KAPPA).cdf)
    assert ks.pvalue > 1e-3


def test_a_calm_nominal_disperses_into_light_air_from_anywhere():
    d = Dispersion.around(Wind(), M300, "standard", seed=3)
    cs = draws(d)
    s = speeds(cs)
    assert d.calm and abs(s.mean() - CALM_MEAN_MPS) < 4 * s.std(ddof=1) / math.sqrt(len(s))
    b = bearings(cs) % (2 * math.pi)
    assert stats.kstest(b, stats.uniform(0, 2 * math.pi).cdf).pvalue > 1e-3
    dist = d.distributions()
    assert dist["wind_direction"]["distribution"] == "uniform"
    assert dist["wind_speed"]["mean_mps"] == CALM_MEAN_MPS


def test_turbulence_keeps_its_severity_and_scales_with_the_drawn_wind():
    d = Dispersion.around(Wind((10.0, 0.0, 0.0), 4, 12.0), M300, "standard", seed=4)
    for c in draws(d, 200):
        speed = math.hypot(*c.wind.steady_mps[:2])
        assert c.wind.turbulence == 4
        assert c.wind.turbulence_wind_mps == pytest.approx(min(12.0 * speed / 10.0, 60.0))


def test_payload_charge_and_sensors_follow_their_stated_distributions():
    d = Dispersion.around(Wind(), M300, "standard", seed=5)
    cs = draws(d)
    pay = np.array([c.payload_kg for c in cs])
    assert pay.min() >= 0 and pay.max() <= 2.7
    tri = stats.triang(c=1.0 / 2.7, loc=0.0, scale=2.7)  # 0 to 2.7 kg, peak at the 1 kg carried
    assert stats.kstest(pay, tri.cdf).pvalue > 1e-3
    soc = np.array([c.battery_soc for c in cs])
    assert soc.min() >= 1.0 - SOC_SPREAD and soc.max() <= 1.0
    assert stats.kstest(soc, stats.uniform(1.0 - SOC_SPREAD, SOC_SPREAD).cdf).pvalue > 1e-3
    degraded = np.mean([c.sensors == "degraded" for c in cs])
    p = GNSS_MIX["standard"]["degraded"]
    assert abs(degraded - p) < 4 * math.sqrt(p * (1 - p) / len(cs))
    assert {c.sensors for c in cs} == {"standard", "degraded"}
    # a vehicle without a payload station carries none; ideal sensors stay ideal
    f450 = Dispersion.around(Wind(), Loadout(vehicle_spec("f450")), "ideal", seed=5)
    assert {(c.payload_kg, c.sensors) for c in draws(f450, 200)} == {(0.0, "ideal")}
    rtk = {c.sensors for c in draws(Dispersion.around(Wind(), M300, "rtk", 1), 400)}
    assert rtk == {"rtk", "standard", "degraded"}


def test_no_charge_at_or_below_the_landing_reserve_is_drawn():
    """The preflight refuses a pack at or below the reserve (no flight could land above it); a
    dispersed take-off is not made with one either."""
    low = Loadout(vehicle_spec("f450"), battery_soc=0.30)
    d = Dispersion.around(Wind(), low, "ideal", seed=3, reserve=0.25)
    assert d.soc_range == (0.25, 0.30)
    soc = np.array([c.battery_soc for c in draws(d, 300)])
    assert soc.min() > 0.25 and soc.max() <= 0.30
    assert stats.kstest(soc, stats.uniform(0.25, 0.05).cdf).pvalue > 1e-3
    assert "above the 0.25 landing reserve" in d.distributions()["battery_soc"]["rule"]
    # without a reserve given, the nominal less 0.15
    assert Dispersion.around(Wind(), low, "ideal", seed=3).soc_range == (0.15, 0.30)


def test_the_distributions_are_stated_with_their_numbers():
    d = Dispersion.around(Wind((3.0, 4.0, 0.0), 2, 6.0), M300, "rtk", seed=1)
    dist = d.distributions()
    assert dist["wind_speed"]["distribution"] == "Weibull" and dist["wind_speed"]["shape_k"] == 2.0
    assert dist["wind_speed"]["mean_mps"] == pytest.approx(5.0)
    assert dist["wind_direction"]["kappa"] == DIRECTION_KAPPA
    assert dist["payload_kg"]["distribution"] == "triangular" and dist["payload_kg"]["high"] == 2.7
    assert dist["battery_soc"]["low"] == pytest.approx(0.85)
    assert dist["sensors"]["weights"] == GNSS_MIX["rtk"]
    assert dist["turbulence"]["severity"] == 2
    json.dumps(dist, allow_nan=False)


# ------------------------------------------------------------------ the robustness block
def _row(k, flyable, failed=(), margins=(0.5,), terminated=False, **metrics):
    return {
        "index": k,
        "seed": 100 + k,
        "conditions": Dispersion.around(Wind(), M300, "standard", 1).draw(k).as_dict(),
        "flyable": flyable,
        "failed": list(failed),
        "metrics": metrics,
        "margin": min(margins) if margins else None,
        "margins": sorted(margins),
        "critical_check": "cross_track" if margins else None,
        "terminated": terminated,
        "error": None,
    }


@pytest.mark.parametrize("k,n", [(0, 7), (3, 7), (7, 7), (19, 20), (1, 1)])
def test_the_interval_is_clopper_pearson(k, n):
    rows = [_row(i, i < k) for i in range(n)]
    b = robustness(Dispersion.around(Wind(), M300, "standard", 1), rows)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert (b["n"], b["flyable"]) == (n, k) and b["flyable_probability"] == k / n
    assert b["ci95"] == [ci.low, ci.high] and b["ci_method"] == "Clopper-Pearson"
    # the exact interval from the beta quantiles
    lo = 0.0 if k == 0 else stats.beta.ppf(0.025, k, n - k + 1)
    hi = 1.0 if k == n else stats.beta.ppf(0.975, k + 1, n - k)
    assert b["ci95"] == pytest.approx([lo, hi], abs=1e-12)


def test_failures_percentiles_and_the_worst_flight():
    clear = [8.0, 3.0, 9.0, 7.5, 6.0]
    xt = [0.5, 0.9, 0.4, 0.6, 2.0]
    rows = [
        _row(0, True, margins=(0.4, 0.9), min_terrain_clearance_m=clear[0], max_cross_track_m=xt[0]),
        _row(1, False, ["flown_terrain_clearance"], margins=(-0.2,),
             min_terrain_clearance_m=clear[1], max_cross_track_m=xt[1]),
        _row(2, True, margins=(0.1, 0.3), min_terrain_clearance_m=clear[2], max_cross_track_m=xt[2]),
        _row(3, False, ["cross_track", "flown_terrain_clearance"], margins=(-0.5,),
             min_terrain_clearance_m=clear[3], max_cross_track_m=xt[3]),
        _row(4, True, margins=(0.1, 0.2), min_terrain_clearance_m=clear[4], max_cross_track_m=xt[4]),
    ]  # fmt: skip
    d = Dispersion.around(Wind(), M300, "standard", 1)
    b = robustness(d, rows, "validate --scene x --replay-dispersion {k}")
    assert b["failures"] == {"flown_terrain_clearance": 2, "cross_track": 1}
    # pNN is a value at least NN % of the flights do as well as, an order statistic: of 5
    # flights p99 and p95 are the worst (interpolation would put 1 of 5 below "p99"), p50 the
    # third; a clearance's worst is its least (higher is better), a cross-track's its largest
    assert b["p99"]["min_terrain_clearance_m"] == b["p95"]["min_terrain_clearance_m"] == 3.0
    assert b["p99"]["max_cross_track_m"] == b["p95"]["max_cross_track_m"] == 2.0
    assert b["p50"]["max_cross_track_m"] == 0.6 and b["p50"]["min_terrain_clearance_m"] == 7.5
    for q in (50, 95, 99):  # at least q % of the flights do as well as pq
        assert np.mean(np.array(clear) >= b[f"p{q}"]["min_terrain_clearance_m"]) >= q / 100
        assert np.mean(np.array(xt) <= b[f"p{q}"]["max_cross_track_m"]) >= q / 100
    # the worst: a failing flight before a flyable one, the smallest margin first
    w = b["worst"]
    assert (w["index"], w["seed"], w["verdict"]) == (3, 103, "unflyable")
    assert w["failed"] == ["cross_track", "flown_terrain_clearance"]
    assert w["conditions"] == rows[3]["conditions"]
    assert w["replay"] == "validate --scene x --replay-dispersion 3"
    assert [f["index"] for f in b["flights"]] == [0, 1, 2, 3, 4]
    # among flyable flights: the smallest margin, and on a tie the next smallest
    b = robustness(d, [rows[0], rows[2], rows[4]])
    assert b["worst"]["index"] == 4
    # a flight that ended early is worse than one that failed a check
    rows.append(_row(5, False, ["crash_or_loss_of_control"], margins=(0.3,), terminated=True))
    assert robustness(d, rows)["worst"]["index"] == 5
    json.dumps(robustness(d, rows), allow_nan=False)


def test_margins_are_fractions_of_the_limit_on_flight_checks_only():
    from validation.checks import check

    cs = [
        check("planned_terrain_clearance", True, 2.0, 1.0, "m", "min"),  # a plan check: left out
        check("crash_or_loss_of_control", True, 0.0, 0.0, "", "max"),  # yes or no: left out
        check("flown_terrain_clearance", True, 6.0, 5.0, "m", "min"),
        check("cross_track", True, 1.0, 5.0, "m", "max"),
        check("flown_building_distance", True, 0.3, 0.0, "m", "min"),  # limit 0: in metres
        check("flown_ceiling", True, 50.0, math.inf, "m AGL", "max"),  # no ceiling: left out
        check("motor_saturation", True, 0.01, 0.05, "fraction", "max"),  # a small limit
    ]
    assert check_margins(cs) == pytest.approx(
        {
            "flown_terrain_clearance": 0.2,
            "cross_track": 0.8,
            "flown_building_distance": 0.3,
            "motor_saturation": 0.8,
        }
    )


def test_percentiles_leave_out_what_no_flight_measured():
    p = percentiles([{"metrics": {"max_tilt_deg": 3.0}}, {"metrics": {"max_tilt_deg": None}}])
    assert p == {
        "p50": {"max_tilt_deg": 3.0},
        "p95": {"max_tilt_deg": 3.0},
        "p99": {"max_tilt_deg": 3.0},
    }


def test_the_spread_about_the_reference_is_measured_across_the_path():
    curve = np.array([[0.0, 0.0, 10.0], [40.0, 0.0, 10.0], [80.0, 30.0, 14.0]])
    ref = timed_reference(curve, SpeedLimits(cruise_mps=5.0))
    c = ref.curve
    t = np.gradient(c, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    n = np.column_stack([-t[:, 1], t[:, 0], np.zeros(len(c))])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    left = c + 0.5 * n  # one track half a metre to the left, one 0.3 m to the right
    right = c - 0.3 * n
    up = c + [0.0, 0.0, 0.2]
    sp = spread(ref, [left, right, up])
    ok = np.isfinite(sp["lateral_low"])
    assert ok.mean() > 0.9
    assert sp["lateral_low"][ok] == pytest.approx(-0.3, abs=0.02)
    assert sp["lateral_high"][ok] == pytest.approx(0.5, abs=0.02)
    # the vertical offset across the path (0.2 m up, less the part along a climbing tangent)
    assert sp["vertical_high"][ok] == pytest.approx(0.2, abs=0.01)
    assert sp["vertical_low"][ok] == pytest.approx(0.0, abs=0.02)


# ------------------------------------------------------------------ validate --dispersions
GATES = """
[limits]
max_wind_mps = 0.1
[gates]
"robustness.flyable_probability" = { min = 0.5 }
"robustness.p99.max_cross_track_m" = { max = 5.0 }
"""


@pytest.fixture(scope="module")
def dispersed(tmp_path_factory):
    """One small paper run with three dispersed flights, its gates tightened so that the drawn
    winds (light air around a calm nominal) break the mean-wind limit the calm nominal keeps."""
    d = tmp_path_factory.mktemp("dispersed")
    (d / "gates.toml").write_text(GATES)
    out = d / "run"
    argv = ["--scene", "paper", *SMALL, "--dispersions", "3", "--workers", "2", "--out", str(out)]
    argv += ["--gates", str(d / "gates.toml")]
    code = cli.main(argv)
    return d, argv, code, json.loads((out / "report.json").read_text())


@pytest.mark.slow  # shares one run with dispersed flights on rtk sensors
def test_the_report_holds_the_robustness_of_the_dispersed_flights(dispersed):
    _, _, _, report = dispersed
    b = report["robustness"]
    assert report["verdict"] == "flyable"  # the nominal: calm
    keys = {"n", "flyable", "flyable_probability", "ci95", "ci_method", "distributions"}
    assert keys | {"failures", "p50", "p95", "p99", "worst", "flights"} <= set(b)
    assert b["n"] == 3 and len(b["flights"]) == 3
    assert [f["index"] for f in b["flights"]] == [0, 1, 2]
    assert [f["seed"] for f in b["flights"]] == [flight_seed(1, k) for k in range(3)]
    k = sum(f["flyable"] for f in b["flights"])
    assert b["flyable"] == k and b["flyable_probability"] == k / 3
    ci = stats.binomtest(k, 3).proportion_ci(method="exact")
    assert b["ci95"] == [ci.low, ci.high]
    # each flight's conditions are its draws, and its failures are counted by check id
    nominal = b["distributions"]["sensors"]["nominal"]
    d = Dispersion.around(Wind(), scene_loadout(load_scene("paper")), nominal, 1)
    for f in b["flights"]:
        assert f["conditions"] == d.draw(f["index"]).as_dict()
    counted = {}
    for f in b["flights"]:
        for cid in f["failed"]:
            counted[cid] = counted.get(cid, 0) + 1
    assert b["failures"] == counted and counted.get("mean_wind", 0) >= 1
    for f in b["flights"]:
        assert f["flyable"] == (not f["failed"])
        assert set(f["metrics"]) >= {"min_terrain_clearance_m", "max_cross_track_m"}
    xt = [f["metrics"]["max_cross_track_m"] for f in b["flights"]]
    assert b["p99"]["max_cross_track_m"] == max(xt)  # of 3 flights, the worst: an order statistic
    assert b["worst"]["index"] in (0, 1, 2) and b["worst"]["verdict"] == "unflyable"
    assert report["timings_s"]["dispersions"] > 0


@pytest.mark.slow  # shares one run with dispersed flights on rtk sensors
def test_a_gate_on_the_probability_fails_and_names_the_worst_flight(dispersed, capsys):
    _, _, code, report = dispersed
    b = report["robustness"]
    assert b["flyable_probability"] < 0.5  # the drawn winds broke the tightened limit
    assert code == 1 and report["exit_code"] == 1
    gate = next(g for g in report["gates"] if "flyable_probability" in g["name"])
    w = b["worst"]
    assert not gate["passed"]
    assert f"worst flight: {w['index']} of 3 (seed {w['seed']})" in gate["detail"]
    assert f"--replay-dispersion {w['index']}" in gate["detail"] and "wind " in gate["detail"]
    held = next(g for g in report["gates"] if "p99.max_cross_track_m" in g["name"])
    assert held["passed"] and held["detail"] == ""


@pytest.mark.slow  # shares one run with dispersed flights on rtk sensors
def test_the_replay_flies_the_run_s_flight_exactly(dispersed, tmp_path):
    _, _, _, report = dispersed
    w = report["robustness"]["worst"]
    argv = w["replay"].split()[1:] + ["--out", str(tmp_path / "replay")]
    assert "--gates" in argv  # the same limits, so the same checks
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(argv) == 1  # that flight broke the mean-wind limit
    r = json.loads((tmp_path / "replay" / "report.json").read_text())
    (line,) = [v for v in buf.getvalue().splitlines() if v.startswith("replay ")]
    assert f"dispersed flight {w['index']} of " in line and str(w["seed"]) in line
    assert conditions_words(r["dispersion"]["conditions"]) in line  # not the nominal's
    flight = report["robustness"]["flights"][w["index"]]
    assert r["dispersion"]["index"] == w["index"] and r["dispersion"]["seed"] == w["seed"]
    assert r["dispersion"]["conditions"] == flight["conditions"]
    assert r["seed"] == 1 and r["plan"] == report["plan"] | {
        "plan_time_s": r["plan"]["plan_time_s"]
    }
    machine = {"wall_time_s", "real_time_factor"}
    same = {k: v for k, v in r["flight"].items() if k in flight["metrics"] and k not in machine}
    assert same == {k: v for k, v in flight["metrics"].items() if k not in machine}
    assert sorted(c["id"] for c in r["checks"] if not c["passed"]) == sorted(flight["failed"])
    assert "robustness" not in r and not any("robustness" in g["name"] for g in r["gates"])
    assert r["vehicle"]["battery_soc"] == flight["conditions"]["battery_soc"]
    assert (tmp_path / "replay" / "paper.rrd").exists()


@pytest.mark.slow  # shares one run with dispersed flights on rtk sensors
def test_the_recording_holds_every_dispersed_track_and_the_worst_flight(dispersed):
    from rerun.chunk import RrdReader

    d, _, _, report = dispersed
    by = {}
    for c in RrdReader(str(d / "run" / "paper.rrd")).stream().to_chunks():
        by.setdefault(c.entity_path, []).append(c)
    for ent in (
        "/flight/dispersions/tracks",
        "/flight/dispersions/envelope",
        "/flight/dispersions/worst/path",
        "/flight/dispersions/worst/vehicle",
        "/metrics/clearance/worst_dispersion",
        "/metrics/dispersion_spread/lateral_high",
    ):
        assert ent in by, ent
    strips = by["/flight/dispersions/tracks"][0].to_record_batch().column("LineStrips3D:strips")
    assert len(strips.to_pylist()[0]) == 3  # one a flight
    clear = []
    for c in by["/metrics/clearance/worst_dispersion"]:
        clear += [v[0] for v in c.to_record_batch().column("Scalars:scalars").to_pylist()]
    worst = report["robustness"]["flights"][report["robustness"]["worst"]["index"]]
    # the recorded series is the whole flight, pads included; the metric is the least clearance
    # where the full clearance is due (off the pads and their approaches)
    least = worst["metrics"]["min_terrain_clearance_m"]
    assert min(clear) <= least + 1e-9 and any(abs(v - least) < 1e-9 for v in clear)


@pytest.mark.slow
def test_the_dask_path_flies_the_same_flights(dispersed, tmp_path):
    from distributed import LocalCluster

    _, argv, _, report = dispersed
    i = argv.index("--workers")
    argv = argv[:i] + argv[i + 2 :]
    argv[argv.index("--dispersions") + 1] = "2"
    argv[argv.index("--out") + 1] = str(tmp_path / "dask")
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        assert cli.main([*argv, "--scheduler", cluster.scheduler_address, "--quiet"]) == 1
    r = json.loads((tmp_path / "dask" / "report.json").read_text())["robustness"]
    machine = {"wall_time_s", "real_time_factor"}

    def figures(f):
        return {k: v for k, v in f["metrics"].items() if k not in machine}, f["conditions"]

    # flights 0 and 1 of two are flights 0 and 1 of three, and Dask flies them as a pool does
    assert [figures(f) for f in r["flights"]] == [
        figures(f) for f in report["robustness"]["flights"][:2]
    ]


# ------------------------------------------------------------------ campaigns
@pytest.mark.slow
def test_a_campaign_gives_each_algorithm_its_flyable_probability(tmp_path, capsys):
    out = tmp_path / "c"
    argv = ["campaign", "--scene", "paper", "--algorithms", "psoba", "--runs", "2"]
    argv += ["--workers", "2", *SMALL, "--dispersions", "2", "--out", str(out)]
    argv += ["--sensors", "ideal"]  # the true state: quick flights (ideal stays ideal)
    assert cli.main(argv) == 0
    data = json.loads((out / "campaign.json").read_text())
    assert data["spec"]["dispersions"] == 2
    s = data["summary"]["algorithms"]["psoba"]
    rows = data["rows"]
    k = sum(r["dispersion_flyable"] for r in rows)
    assert s["dispersion_flights"] == 4 and s["dispersion_flyable"] == k
    from validation.campaign.stats import run_bootstrap_interval  # the run as the unit

    ci = run_bootstrap_interval(
        [r["dispersion_flyable"] for r in sorted(rows, key=lambda r: r["run"])], [2, 2]
    )
    assert s["flyable_probability"] == k / 4 and s["flyable_probability_ci95"] == list(ci)
    assert all(r["dispersion_flights"] == 2 for r in rows)
    printed = capsys.readouterr().out
    assert "PSOBA under dispersions:" in printed and "bootstrap over its 2 runs" in printed
    header = (out / "campaign.csv").read_text().splitlines()[0]
    assert "flyable_probability" in header and "dispersion_flyable" in header


def test_campaign_gates_bound_the_flyable_probability(tmp_path):
    from validation.campaign.gates import evaluate_campaign_gates, load_campaign_gates

    f = tmp_path / "g.toml"
    f.write_text('[campaign]\n"psoba.flyable_probability" = { min = 0.9 }\n')
    g = load_campaign_gates(f)
    summary = {"algorithms": {"psoba": {"flyable_probability": 0.75}}}
    (res,) = evaluate_campaign_gates(summary, g, None)
    assert not res.passed and res.value == 0.75


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "extra,words",
    [
        (["--dispersions", "0"], "--dispersions: 0 is too small"),
        (["--dispersions", "-3"], "--dispersions: -3 is negative"),
        (["--dispersions", "abc"], "'abc' is not a whole number"),
        (["--dispersions", "2", "--sensors", "nosuch"], "nosuch"),
        (["--dispersions", "3", "--replay-dispersion", "3"], "flights 0 to 2"),
        (["--dispersions", "3", "--replay-dispersion", "-1"], "--replay-dispersion"),
        (["--replay-dispersion", "0"], "needs the run's --dispersions N"),
        (["--workers", "2"], "are for the flights of --dispersions"),
        (["--dispersions", "3", "--replay-dispersion", "1", "--workers", "1"], "flies one flight"),
        (["--dispersions", "2", "--workers", "0"], "--workers 0"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(extra, words, tmp_path, capsys):
    out = tmp_path / "o"
    code = cli.main(["--scene", "paper", *SMALL, "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and words in err, err
    assert "Traceback" not in err and not out.exists()


def test_a_gates_file_knows_the_robustness_metrics(tmp_path):
    from validation.gates import load_gates

    f = tmp_path / "g.toml"
    f.write_text('[gates]\n"robustness.p95.max_tilt_deg" = { max = 20.0 }\n')
    assert load_gates(f).bounds == {"robustness.p95.max_tilt_deg": (None, 20.0)}
    f.write_text('[gates]\n"robustness.p90.max_tilt_deg" = { max = 20.0 }\n')
    with pytest.raises(ValueError, match="unknown metric"):
        load_gates(f)


def test_a_campaign_refuses_dispersions_without_flights(tmp_path, capsys):
    argv = ["campaign", "--scene", "paper", "--no-fly", "--dispersions", "2"]
    assert cli.main([*argv, "--out", str(tmp_path / "c")]) == 2
    assert "drop --no-fly" in capsys.readouterr().err and not (tmp_path / "c").exists()


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        kids += [int(k) for k in (task / "children").read_text().split()]
    return kids


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_during_the_dispersions_leaves_nothing_that_looks_finished(tmp_path):
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "validation.cli", "--scene", "paper", *SMALL]
    cmd += ["--dispersions", "200", "--workers", "2", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    deadline = time.monotonic() + 120  # a safety net, not a measurement
    while not _children(proc.pid):  # the worker pool exists only while the dispersions fly
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the dispersions never started"
        time.sleep(0.05)
    kids = _children(proc.pid)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    err = err.decode()
    assert proc.returncode == 130 and "interrupted; nothing was written" in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert list(out.iterdir()) == []  # no report, no recording, no staging folder
    while any(Path(f"/proc/{k}").exists() for k in kids):  # the workers go with the command
        assert time.monotonic() < deadline, "a worker outlived the command"
        time.sleep(0.05)
