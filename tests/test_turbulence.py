"""Our low-altitude Dryden turbulence: σ and spectra against MIL-F-8785C, from the height above
ground (not above sea level), and the mean wind's profile."""

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.signal import welch

from flightsim.frames import FT, TangentPlane
from flightsim.turbulence import HOVER_FLOOR_MPS, Dryden, dryden_params, wind_factor
from flightsim.vehicle import Quadcopter, State

DT = 0.02
SEEDS = range(6)  # independent 600 s records: one alone holds ~45 correlation times of u


def _records(height, airspeed, w20, seconds=600.0):
    out = []
    for seed in SEEDS:
        d = Dryden(seed, DT)
        out.append(np.array([d.step(height, airspeed, w20) for _ in range(int(seconds / DT))]))
    return np.stack(out)


@pytest.fixture(scope="module")
def at_50m():
    return _records(50.0, 15.0, 15.0)


def test_the_low_altitude_sigmas_and_scales():
    su, sv, sw, lu, _lv, lw = dryden_params(50.0, 15.0)
    h = 50.0 / FT
    assert sw == pytest.approx(1.5) and lw == pytest.approx(50.0)
    assert su == sv == pytest.approx(1.5 / (0.177 + 0.000823 * h) ** 0.4)
    assert lu == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * FT)
    assert dryden_params(5000.0, 15.0) == dryden_params(1000 * FT, 15.0)  # held at 1000 ft


def test_over_600_s_at_50_m_the_three_sigmas_match_the_model(at_50m):
    model = np.array(dryden_params(50.0, 15.0)[:3])
    measured = np.sqrt((at_50m**2).mean(axis=(0, 1)))
    np.testing.assert_allclose(measured, model, rtol=0.15)
    for rec in at_50m:  # and each 600 s record on its own, within what 600 s can say
        np.testing.assert_allclose(np.sqrt((rec**2).mean(axis=0)), model, rtol=0.3)


def _dryden_u(x):
    return 1.0 / (1.0 + x * x)


def _dryden_vw(x):
    return (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2


@pytest.mark.parametrize("axis, shape", [(0, _dryden_u), (2, _dryden_vw)])
def test_the_spectrum_has_drydens_corner(at_50m, axis, shape):
    V = 15.0
    L = dryden_params(50.0, 15.0)[3 + axis]
    f, p = welch(at_50m[:, :, axis], fs=1 / DT, nperseg=4096, axis=-1)
    p = p.mean(axis=0)
    w = 2 * math.pi * f
    band = (w > 0.05 * V / L) & (w < 20 * V / L)

    def log_psd(w, log_a, t):
        return log_a + np.log(shape(w * t))

    (_log_a, t), _ = curve_fit(log_psd, w[band], np.log(p[band]), p0=[0.0, 0.5 * L / V])
    assert t == pytest.approx(L / V, rel=0.2)  # the corner ω = V/L


def test_a_hover_in_still_air_still_meets_new_air():
    d = Dryden(3, DT)
    g = np.array([d.step(50.0, 0.0, 15.0) for _ in range(int(300 / DT))])
    # the frozen field moves past at the floor speed: many correlation times of w in 300 s
    t_w = dryden_params(50.0, 15.0)[5] / HOVER_FLOOR_MPS
    assert 300 / t_w > 10 and np.std(np.diff(g[:, 2])) > 0


def test_the_mean_wind_grows_with_height_above_ground():
    assert wind_factor(10.0) == 1.0
    assert wind_factor(50.0) == pytest.approx(5 ** (1 / 7))
    assert wind_factor(0.0) == wind_factor(1.0) < wind_factor(2.0)


def test_the_vehicle_takes_the_turbulence_from_the_height_above_ground():
    """At 50 m above 1500 m terrain σ_w is 0.1·W20 (JSBSim's own, from the height above sea
    level, was 2–3× that): the gusts written into JSBSim's properties, over 120 s."""
    q = Quadcopter(TangentPlane(36.5, -84.0), 500.0)
    q.reset(0.0, 0.0, 1550.0, 0.0, 1500.0, 0.0, seed=4)
    q.set_wind((10.0, 0.0, 0.0))
    q.set_turbulence(3, 15.0)
    at_rest = State(0.0, 0.0, 1550.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    w, east = [], []
    for _ in range(int(120 / (q.weather_every * q.dt))):
        q.update_weather(50.0, at_rest)
        w.append(-q.fdm["atmosphere/gust-down-fps"] * FT)
        east.append(q.fdm["atmosphere/wind-east-fps"] * FT)
    assert q.fdm["atmosphere/turb-type"] == 0
    assert np.std(w) == pytest.approx(1.5, rel=0.3)
    # over the ground: the local wind over the map's east scale 1550 m up (frames.TangentPlane)
    assert east[-1] == pytest.approx(10.0 * wind_factor(50.0) / q.plane.scale(36.5, 1550.0)[0])


def test_the_noise_is_not_the_planners_stream_of_the_same_seed():
    # the planner draws from default_rng(seed): the turbulence's white noise is another stream
    d = Dryden(1, DT)
    first = np.array([d._n() for _ in range(20)])
    assert not np.allclose(first, np.random.default_rng(1).standard_normal(3 * 4096)[:20])
    again = Dryden(1, DT)
    assert np.array_equal([again._n() for _ in range(20)], first)  # still seeded
