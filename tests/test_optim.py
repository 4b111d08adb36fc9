"""One contract suite over the optimiser registry, plus each algorithm's own behaviour."""

import numpy as np
import pytest

from psoba.errors import InputError
from psoba.optim import ALGORITHMS, BA, PSOBA, BAParams, PSOBAParams, minimize

CENTRE = np.linspace(0.2, 0.8, 10)


def sphere(x):
    return np.sum((x - CENTRE) ** 2, axis=1)


@pytest.fixture(params=sorted(ALGORITHMS))
def name(request):
    return request.param


def small(name, **kw):
    return ALGORITHMS[name].Params(pop=30, **kw)


def test_candidates_stay_in_the_unit_cube(name):
    seen = []

    def f(x):
        seen.append(x.copy())
        return sphere(x) + 100 * np.sum(x, axis=1)  # pushes every algorithm against the bound 0

    minimize(f, 10, name, small(name), iterations=30, rng=0)
    allx = np.vstack(seen)
    assert allx.min() >= 0.0 and allx.max() <= 1.0


def test_same_seed_same_result_other_seed_other_result(name):
    a = minimize(sphere, 10, name, small(name), iterations=20, rng=7)
    b = minimize(sphere, 10, name, small(name), iterations=20, rng=7)
    c = minimize(sphere, 10, name, small(name), iterations=20, rng=8)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history, b.history)
    assert a.nfev == b.nfev and a.seed == 7
    assert not np.array_equal(a.x, c.x)


def test_history_is_best_so_far_and_final_iteration_is_the_last_improvement(name):
    r = minimize(sphere, 10, name, small(name), iterations=40, rng=1)
    h = r.history
    assert h.shape == (41,)
    assert np.all(np.diff(h) <= 0)
    assert h[-1] == r.fun == pytest.approx(float(sphere(r.x[None])[0]))
    k = r.final_iteration
    assert h[k] == r.fun and (k == 0 or h[k - 1] > r.fun)
    assert r.nit == 40 and r.nfev >= 30 * 41


def test_nan_fitness_is_worse_than_anything(name):
    def f(x):
        out = sphere(x)
        out[x[:, 0] > 0.5] = np.nan  # half the cube answers NaN
        return out

    r = minimize(f, 10, name, small(name), iterations=30, rng=2)
    assert np.isfinite(r.fun) and r.x[0] <= 0.5 and r.success


@pytest.mark.parametrize(
    ("algo", "limit"),
    # a 10-D sphere, population 30, 150 iterations (the best of the initial population is about
    # 0.3). BA's unbounded velocities keep it the weakest: it gets within 5e-2, the others far closer.
    [("ba", 5e-2), ("deba", 1e-4), ("pso", 1e-7), ("psoba", 1e-6)],
)
def test_solves_a_convex_problem_within_budget(algo, limit):
    for seed in range(3):
        r = minimize(sphere, 10, algo, small(algo), iterations=150, rng=seed)
        assert r.fun < limit, (algo, seed, r.fun)
        assert r.fun < 0.2 * r.history[0]


def test_bad_parameters_are_value_errors():
    with pytest.raises(InputError, match="at least 4"):
        BAParams(pop=3)
    with pytest.raises(InputError, match="iterations"):
        minimize(sphere, 10, "ba", iterations=0)
    with pytest.raises(InputError, match="unknown algorithm 'cmaes'"):
        minimize(sphere, 10, "cmaes")
    with pytest.raises(InputError, match="PSOBAParams"):
        minimize(sphere, 10, "psoba", BAParams())
    with pytest.raises(ValueError):
        PSOBAParams(w=float("nan"))


def test_ba_bats_are_attracted_to_the_best():
    # With the local walk switched off (r = 1), Eq. 14 must pull every velocity toward x*.
    rng = np.random.default_rng(0)
    p = BAParams(pop=8, pulse0=1.0)
    x = rng.random((8, 4))
    s = BA.init(rng, x, np.sum(x**2, axis=1), p)
    _, s2 = BA.ask(rng, s, p)
    toward = np.sum(s2.v * (s.best_x - s.x), axis=1)
    assert np.all(toward >= 0) and np.any(toward > 0)


def test_loudness_and_pulse_rate_adapt_on_acceptance():
    rng = np.random.default_rng(3)
    p = BAParams(pop=20)
    x = rng.random((20, 5))
    s = BA.init(rng, x, np.sum((x - 0.5) ** 2, axis=1), p)
    for _ in range(10):
        cand, s = BA.ask(rng, s, p)
        s = BA.tell(cand, np.sum((cand - 0.5) ** 2, axis=1), s, p, rng)
    assert np.all(s.A <= p.loudness0) and np.any(s.A < p.loudness0)
    changed = s.A < p.loudness0
    # r_i = r0·(1 − e^(−γt)) for the iteration t of the bat's last acceptance
    assert np.all(s.r[changed] > 0) and np.all(s.r[changed] <= p.pulse0)


def test_psoba_particles_move_even_when_bats_reject():
    rng = np.random.default_rng(4)
    p = PSOBAParams(pop=10, pulse0=0.0)  # always the local branch
    x = rng.random((10, 6))
    s = PSOBA.init(rng, x, np.full(10, 1.0), p)
    cand, s2 = PSOBA.ask(rng, s, p)
    assert cand.shape == (20, 6)  # the walk and the particle move for every bat
    s3 = PSOBA.tell(cand, np.full(20, 5.0), s2, p, rng)  # everything worse: no bat moves
    np.testing.assert_array_equal(s3.x, s.x)
    assert not np.array_equal(s3.pending["px"], s.pending["px"])
