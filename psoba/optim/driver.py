"""The driver :func:`minimize`: runs any registered :class:`~psoba.optim.protocol.Algorithm`.

It does the bookkeeping the algorithms share: the initial population, NaN fitness mapped to +inf
(in one place), the best-so-far (:class:`Best`, updated here and nowhere else), its history per
iteration, the iteration at which it last improved (the paper's "final number of iterations"),
the number of evaluations and the seed. The budget is a number of iterations, a number of
evaluations, or both (whichever is reached first).

An objective may return the fitness alone, or a pair (fitness, total violation) of (m,) arrays
from one evaluation: candidates are then compared by Deb's feasibility rules
(:mod:`psoba.optim.rules`) everywhere, here and in every algorithm; with the fitness alone every
violation is 0 and the rules are the plain comparisons of fitness.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError, require_int
from .protocol import AnyAlgorithm
from .registry import get_algorithm
from .rules import best_index, better, not_worse, violations


@dataclass(frozen=True, eq=False)
class Best:
    """The best point evaluated so far, x (D,), its fitness f and its total violation cv."""

    x: np.ndarray
    f: float
    cv: float = 0.0

    @classmethod
    def of(cls, x: np.ndarray, f: np.ndarray, cv: np.ndarray | None = None) -> Best:
        """The best of points x (m, D) with fitness f (m,) and violation cv (m,; None: 0): the
        first of the lowest (``rules.best_index``)."""
        cv = violations(cv, len(f))
        i = best_index(f, cv)
        return cls(x[i].copy(), float(f[i]), float(cv[i]))

    def update(self, x: np.ndarray, f: np.ndarray, cv: np.ndarray | None = None) -> Best:
        """The best after also evaluating x (m, D) to f (m,) and cv: the first of their best
        replaces this one if it is no worse (a tie moves the best to the newer point)."""
        cv = violations(cv, len(f))
        i = best_index(f, cv)
        if not_worse(f[i], cv[i], self.f, self.cv):
            return Best(x[i].copy(), float(f[i]), float(cv[i]))
        return self

    def beats(self, other: Best) -> bool:
        """This best is strictly better than ``other`` (``rules.better``)."""
        return bool(better(self.f, self.cv, other.f, other.cv))


@dataclass(frozen=True, eq=False)
class OptimResult:
    """Outcome of :func:`minimize` (field names after scipy.optimize.OptimizeResult).

    Attributes:
        x: (D,) best point found; fun: its fitness.
        nit: iterations run; nfev: objective evaluations (points, initial population included).
        history: (nit + 1,) best-so-far fitness after the initial population and each iteration.
        nfev_history: (nit + 1,) evaluations made by then (the abscissa of convergence against
            evaluations).
        final_iteration: the iteration at which the best last improved (0: never after init).
        violation: the best's total constraint violation (0 when the objective gave none);
        violation_history: (nit + 1,) the best-so-far's violation after each iteration.
        seed: the seed the rng was made from, where known; algorithm, params: what ran.
        message: why it stopped; success: whether the best is finite.
        time_s: wall time of the run.
    """

    x: np.ndarray
    fun: float
    nit: int
    nfev: int
    history: np.ndarray
    nfev_history: np.ndarray
    final_iteration: int
    algorithm: str
    params: Any
    seed: Any
    message: str
    success: bool
    time_s: float
    violation: float = 0.0
    violation_history: np.ndarray | None = None


def _evaluated(out, n: int) -> tuple[np.ndarray, np.ndarray | None]:
    """(fitness, violation or None) of what the objective returned for n points."""
    if isinstance(out, tuple):
        f, cv = out
        return _safe(f, n), violations(cv, n)
    return _safe(out, n), None


def _safe(f: np.ndarray, n: int) -> np.ndarray:
    f = np.asarray(f, dtype=np.float64).reshape(-1)
    if f.shape != (n,):
        raise ValueError(f"the objective returned {f.shape[0]} values for {n} points")
    return np.where(np.isnan(f), np.inf, f)  # NaN is worse than anything, in one place


_BLAS = None


@contextlib.contextmanager
def one_blas_thread():
    """Run the block with one BLAS thread. The population's matrix products are small (a few
    hundred rows): threads gain little on them, and on a busy machine threads that wait for each
    other cost more than the work (a plan of ``paper`` took 1.9 times as long with 2 threads on
    2 cores under a load of 5). Campaign and Dask workers run one thread each already."""
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController()
    with _BLAS.limit(limits=1, user_api="blas"):
        yield


def _checked_params(alg: AnyAlgorithm, params: Any) -> Any:
    if params is None:
        return alg.Params()
    if not isinstance(params, alg.Params):
        raise InputError(f"{alg.name} takes {alg.Params.__name__}, not {type(params).__name__}")
    return params


def minimize(
    objective: Callable[[np.ndarray], np.ndarray],
    dim: int,
    algorithm: str = "psoba",
    params: Any = None,
    *,
    iterations: int | None = 50,
    max_evaluations: int | None = None,
    rng: np.random.Generator | int | None = None,
    callback: Callable[[int, float], None] | None = None,
    init: Callable[[np.random.Generator, int], np.ndarray] | None = None,
) -> OptimResult:
    """Minimise a vectorised objective over the unit cube [0, 1]^dim.

    Args:
        objective: maps (m, dim) points to (m,) fitness values, or to a pair (fitness,
            violation) of (m,) arrays: the candidates are then compared by the feasibility rules
            (``psoba.optim.rules``).
        algorithm: a name of the registry (:func:`~psoba.optim.algorithm_names`).
        params: the algorithm's parameter dataclass (its defaults: the paper's).
        iterations: number of iterations (the paper: 50); None: no limit on iterations.
        max_evaluations: evaluations the run may make, the initial population's included; an
            iteration whose candidates would exceed it is not evaluated, and the run stops
            (so ``nfev`` ≤ max_evaluations, short of it by less than one iteration's batch).
            None: no limit on evaluations. At least one of the two limits must be given.
        rng: a Generator, or a seed for ``np.random.default_rng``.
        callback: called as callback(iteration, best_so_far) after each iteration.
        init: draws the initial population as init(rng, pop) -> (pop, dim) points of the cube;
            uniform over the cube by default.
    """
    alg = get_algorithm(algorithm)
    params = _checked_params(alg, params)
    if iterations is None and max_evaluations is None:
        raise InputError("give a budget: a number of iterations, of evaluations, or both")
    if iterations is not None:
        require_int(iterations, "iterations", 1, "the paper uses 50")
    if max_evaluations is not None:
        require_int(
            max_evaluations, "max_evaluations", params.pop, "at least the initial population"
        )
    require_int(dim, "dimension", 1)
    seed = rng if isinstance(rng, int | np.integer) else None
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    with one_blas_thread():  # see one_blas_thread
        t0 = time.perf_counter()
        x0 = (
            rng.random((params.pop, dim))
            if init is None
            else np.clip(np.asarray(init(rng, params.pop), float), 0.0, 1.0)
        )
        if x0.shape != (params.pop, dim):
            raise ValueError(f"init returned shape {x0.shape}, expected {(params.pop, dim)}")
        f0, v0 = _evaluated(objective(x0), params.pop)
        nfev = params.pop
        state = alg.init(rng, x0, f0, params) if v0 is None else alg.init(rng, x0, f0, params, v0)
        best = Best.of(x0, f0, v0)
        history, nfev_history, cv_history = [best.f], [nfev], [best.cv]
        last = it = 0
        stop = "maximum number of iterations ({}) reached"
        while iterations is None or it < iterations:
            cand, state_next = alg.ask(rng, state, best.x, params)
            if max_evaluations is not None and nfev + cand.shape[0] > max_evaluations:
                stop = f"evaluation budget ({max_evaluations}) reached after {{}} iterations"
                break
            it += 1
            state = state_next
            fc, vc = _evaluated(objective(cand), cand.shape[0])
            nfev += cand.shape[0]
            before, best = best, best.update(cand, fc, vc)
            if vc is None:
                state = alg.tell(rng, cand, fc, state, params)
            else:
                state = alg.tell(rng, cand, fc, state, params, violation=vc)
            if best.beats(before):
                last = it
            history.append(best.f)
            nfev_history.append(nfev)
            cv_history.append(best.cv)
            if callback is not None:
                callback(it, best.f)
    success = bool(np.isfinite(best.f))
    return OptimResult(
        x=best.x.copy(),
        fun=best.f,
        nit=it,
        nfev=nfev,
        history=np.array(history),
        nfev_history=np.array(nfev_history),
        final_iteration=last,
        algorithm=alg.name,
        params=params,
        seed=seed,
        message=stop.format(it) if success else "no finite fitness found",
        success=success,
        time_s=time.perf_counter() - t0,
        violation=best.cv,
        violation_history=np.array(cv_history),
    )
