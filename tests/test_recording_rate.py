"""The recording's rates: thinned series within their tolerance of the full ones, full rate
around every failed check's worst point, rows per flown minute bounded (counted, not timed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from validation.recording_rate import FLOOR_S, FULL_RATE_S, near, periodic, thin


def _line(t, y, idx):
    return np.interp(t, t[idx], y[idx])


def test_thin_keeps_the_line_within_tolerance_and_keeps_what_it_is_told():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 120.0, 0.02)
    y = np.sin(t / 7.0) * 5 + 0.3 * np.sin(t * 3.1) + rng.normal(0, 0.02, len(t))
    y[3000] = 9.0  # a spike: the series' maximum
    keep = near(t, [40.0])
    idx = thin(t, y, 0.05, keep)
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == len(t) - 1
    assert np.abs(_line(t, y, idx) - y).max() <= 0.05 + 1e-12
    assert set(np.flatnonzero(keep)) <= set(idx)  # full rate where asked
    assert 3000 in idx and int(np.argmin(y)) in idx  # the extremes
    gaps = np.diff(t[idx])
    assert gaps.max() <= FLOOR_S + 1e-9  # never sparser than the floor
    assert len(idx) < len(t) / 4  # and it does thin


def test_thin_columns_each_within_its_tolerance_and_not_finite_rows_kept():
    t = np.linspace(0.0, 60.0, 3001)
    y = np.column_stack([np.sin(t), 100 * np.cos(t / 3)])
    y[1500, 1] = np.nan
    idx = thin(t, y, [0.01, 0.5])
    assert {1499, 1500, 1501} <= set(idx)
    assert {int(np.nanargmin(y[:, 1])), int(np.nanargmax(y[:, 1]))} <= set(idx)  # not the NaN
    ok = np.isfinite(y[:, 1])
    assert np.abs(_line(t, y[:, 0], idx) - y[:, 0]).max() <= 0.01 + 1e-12
    seg = idx[idx != 1500]
    assert np.abs(np.interp(t, t[seg], y[seg, 1]) - y[:, 1])[ok].max() <= 0.5 + 1e-9


def test_periodic_and_near():
    t = np.arange(0.0, 10.0, 0.02)
    m = near(t, [5.0], 0.11)
    assert np.flatnonzero(m).tolist() == list(range(245, 256))
    idx = periodic(t, 1.0, m)
    assert set(range(245, 256)) <= set(idx) and len(idx) == 11 + 10 + 1 - 1


@pytest.fixture(scope="module")
def failing(tmp_path_factory):
    """paper flown once, judged again with limits just under what it flew (tilt, cross-track,
    climb rate) so that those checks fail at their worst points, and its recording."""
    import dataclasses

    from psoba.scene import load_scene
    from validation.checks import flight_checks, verdict
    from validation.pipeline import make_vehicle, run
    from validation.recording import write_recording

    scene = load_scene("paper")
    o = run(scene)
    flown = {c.id: c.value for c in o.checks}
    limits = dataclasses.replace(
        o.limits,
        max_tilt_deg=0.9 * flown["flown_tilt"],
        max_cross_track_m=0.9 * flown["cross_track"],
        max_climb_mps=0.9 * flown["climb_rate"],
    )
    footprint = make_vehicle(scene, load=o.vehicle).footprint
    planned = [c for c in o.checks if c.id.startswith(("planned_", "path_", "min_segment"))]
    checks = tuple(planned) + tuple(flight_checks(scene, o.log, limits, o.wind, footprint))
    o = dataclasses.replace(o, checks=checks, limits=limits, verdict=verdict(checks))
    path = write_recording(tmp_path_factory.mktemp("rate") / "paper.rrd", o)
    return o, path


def _rows(path):
    from rerun.chunk import RrdReader

    times: dict[str, list] = {}
    for c in RrdReader(str(path)).stream().to_chunks():
        if c.is_static:
            continue
        rb = c.to_record_batch()
        if "sim_time" not in rb.schema.names:
            continue
        col = rb.column("sim_time").to_pylist()
        times.setdefault(c.entity_path, []).extend(
            v.total_seconds() if hasattr(v, "total_seconds") else v * 1e-9 for v in col
        )
    return {k: np.sort(np.array(v)) for k, v in times.items()}


def test_full_rate_around_each_failed_checks_worst_point(failing):
    o, path = failing
    bad = [c for c in o.checks if not c.passed and c.when is not None and math.isfinite(c.when)]
    assert {c.id for c in bad} >= {"flown_tilt", "cross_track", "climb_rate"}, [
        (c.id, c.value) for c in o.checks
    ]
    rows = _rows(path)
    t = o.log.t
    for ent in ("/metrics/tilt/flown", "/metrics/cross_track/error", "/flight/vehicle",
                "/metrics/esc/FR", "/navigation/position/east/error"):  # fmt: skip
        got = rows[ent]
        assert len(got) < len(t)  # thinned elsewhere
        for c in bad:
            want = t[np.abs(t - c.when) <= FULL_RATE_S]
            assert len(want) > 2 * FULL_RATE_S * 40  # the log's own rate, 50 Hz
            hits = np.isclose(want[:, None], got[None, :], atol=1e-6).any(axis=1)
            assert hits.all(), (ent, c.id, int((~hits).sum()))


def test_rows_per_flown_minute_are_bounded(failing):
    from flightsim.trajectory import cross_track
    from validation.recording_series import full_rate

    o, path = failing
    rows = _rows(path)
    log = o.log
    t = log.t
    limit = {c.id: c.limit for c in o.checks}
    bounded = {"clearance": log.clearance, "tilt": np.degrees(log.tilt),
               "cross_track": cross_track(log.reference, log.pos)}  # fmt: skip
    full = full_rate(o, limit, bounded)
    assert full.any() and not full.all()
    series = [k for k in rows if not k.startswith("/plan")]
    assert len(series) > 40  # the flight's, the metrics', the navigation's
    outside = 0  # rows logged where the writer did not ask for full rate
    for k in series:
        i = np.clip(np.searchsorted(t, rows[k] - 1e-9), 0, len(t) - 1)
        outside += int((~full[i]).sum())
    minutes = float((~full).sum()) / len(t) * log.duration_s / 60.0
    per_minute = outside / minutes / len(series)
    # the log's rate is 3000 rows a minute per series; thinned, at most a fifth of it
    assert per_minute < 600, per_minute
