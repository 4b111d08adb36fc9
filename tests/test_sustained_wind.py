"""The mean-wind check judges the sustained wind met (its largest 60 s mean), since the maker's
maximum wind is a sustained wind: 93 s of 19 m/s in a 159 s flight must not pass against a
15 m/s limit because the rest of the flight was calm."""

from types import SimpleNamespace

import numpy as np
import pytest

from validation.checks import SUSTAINED_S, FlyLimits, battery_checks, sustained_wind


def _log(t, wind):
    n = len(t)
    return SimpleNamespace(
        t=t, wind=wind, pos=np.zeros((n, 3)), battery_remaining_frac=float("nan")
    )


def test_a_long_strong_wind_fails_however_calm_the_rest():
    t = np.arange(0.0, 159.0, 0.1)
    wind = np.zeros((len(t), 3))
    strong = (t >= 30.0) & (t < 123.0)  # 93 s from the south at 19 m/s
    wind[strong, 1] = 19.0
    v, k, whole = sustained_wind(t, wind)
    assert v == pytest.approx(19.0) and whole == pytest.approx(19.0 * 93.0 / 159.0, rel=1e-3)
    assert 30.0 + SUSTAINED_S - 0.2 <= t[k] <= 123.0  # a minute inside the strong wind
    (c,) = battery_checks(_log(t, wind), FlyLimits(max_wind_mps=15.0))
    assert c.id == "mean_wind" and not c.passed and c.value == pytest.approx(19.0)
    assert c.extra["flight_mean_mps"] == pytest.approx(whole) and c.when == t[k]
    # the same 19 m/s for 30 s only: no minute of it reaches the limit
    short = np.zeros_like(wind)
    short[(t >= 30.0) & (t < 60.0), 1] = 19.0
    (c,) = battery_checks(_log(t, short), FlyLimits(max_wind_mps=15.0))
    assert c.passed and c.value == pytest.approx(9.5, abs=0.05)


def test_a_flight_shorter_than_a_minute_is_judged_whole_and_gusts_average_out():
    t = np.arange(0.0, 20.0, 0.1)
    wind = np.zeros((len(t), 3))
    wind[:, 0] = 6.0
    wind[::2, 1], wind[1::2, 1] = 3.0, -3.0  # turbulence about the mean
    v, k, whole = sustained_wind(t, wind)
    assert v == pytest.approx(6.0) == pytest.approx(whole) and k == len(t) - 1
