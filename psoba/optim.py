"""Optimisers behind one ask/tell protocol: BA, DE-based BA, PSO and PSOBA (paper §3).

Every optimiser searches the unit cube [0, 1]^D over a (pop, D) float64 array and is three pure
functions of frozen dataclasses (after evosax):

    state = init(rng, population, fitness, params)
    candidates, state = ask(rng, state, params)
    state = tell(candidates, fitness, state, params)

The driver :func:`minimize` does the bookkeeping they share: the initial population, NaN fitness
mapped to +inf (in one place), the best-so-far history per iteration, the iteration at which the
best last improved (the paper's "final number of iterations"), the number of evaluations and the
seed. The algorithms do only their maths; each update line carries its equation.

References:
    BA    X.-S. Yang, "A New Metaheuristic Bat-Inspired Algorithm", NICSO 2010 (paper Eqs. 14–18).
    DEBA  after G.-G. Wang, H. C. Chu, S. Mirjalili, "Three-dimensional path planning for UCAV
          using an improved bat algorithm", Aerospace Science and Technology 49, 2016: the BA local
          branch replaced by DE/rand/1/bin with greedy selection (their exact update is not
          recoverable; ``../shared/MODEL.md``).
    PSO   J. Kennedy, R. Eberhart 1995; Y. Shi, R. Eberhart 1998 (inertia weight), constriction
          constants w = 0.729, c1 = c2 = 1.49445 (paper Eqs. 11–12).
    PSOBA Xue et al. 2024, §3.3 Steps 1–7: BA whose local search competes the Eq. 16 walk with a
          move of a particle swarm that runs beside the bats (own positions, velocities and
          personal bests, the global best shared); the better is the candidate the loudness test
          then accepts or not.

BA is Yang's as written: velocities are not bounded (v accumulates (x* − x)·f), so on hard
problems its bats overshoot to the bounds and it stagnates; that is the weakness PSOBA is
proposed to fix, and it is not "fixed" here in the baseline.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .errors import InputError


# ====================================================================== parameters
def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InputError(msg)


def _finite(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _check_swarm(p) -> None:
    """The PSO coefficients shared by PSO and PSOBA: w, c1, c2 ≥ 0 and v_max in (0, 1]."""
    for name in ("w", "c1", "c2"):
        v = getattr(p, name)
        _check(_finite(v) and v >= 0, f"PSO {name} = {v!r} must be a number ≥ 0")
    _check(_finite(p.v_max) and 0 < p.v_max <= 1, f"v_max = {p.v_max!r} must be in (0, 1]")


@dataclass(frozen=True)
class BAParams:
    """Bat algorithm. Paper Table 2: population 100, r0 = 0.3, A0 = 0.97; α = γ = 0.9.

    ``walk_scale``: Yang's local walk x* + ε·A (ε ∈ [−1, 1]) is a step in the problem's units
    around the best; over the unit cube it is scaled to ``walk_scale`` of the range (default 1 %:
    1.4 m across the paper's box), since unscaled it would land anywhere in the cube and not be
    local at all. Yang's own demo code steps 0.001·N(0, 1), NiaPy 0.1·N(0, 1)·A.
    """

    pop: int = 100
    f_min: float = 0.0
    f_max: float = 2.0
    loudness0: float = 0.97
    pulse0: float = 0.3
    alpha: float = 0.9
    gamma: float = 0.9
    walk_scale: float = 0.01

    def __post_init__(self) -> None:
        _check(
            _finite(self.walk_scale) and 0 < self.walk_scale <= 1,
            f"walk_scale = {self.walk_scale!r} must be in (0, 1]",
        )
        _check(
            isinstance(self.pop, int) and not isinstance(self.pop, bool) and self.pop >= 4,
            f"population {self.pop!r} is too small; give a population of at least 4 (the paper uses 100)",
        )
        _check(
            _finite(self.f_min) and _finite(self.f_max) and self.f_min <= self.f_max,
            f"frequency range [{self.f_min}, {self.f_max}] is not a range; give f_min ≤ f_max",
        )
        _check(
            _finite(self.loudness0) and 0 < self.loudness0 <= 2,
            f"loudness A0 = {self.loudness0!r} must be in (0, 2]",
        )
        _check(
            _finite(self.pulse0) and 0 <= self.pulse0 <= 1,
            f"pulse rate r0 = {self.pulse0!r} must be in [0, 1]",
        )
        _check(
            _finite(self.alpha) and 0 < self.alpha <= 1, f"alpha = {self.alpha!r} must be in (0, 1]"
        )
        _check(_finite(self.gamma) and self.gamma > 0, f"gamma = {self.gamma!r} must be > 0")


@dataclass(frozen=True)
class DEBAParams(BAParams):
    """DE-based bat algorithm: BA plus DE/rand/1/bin with scale F and crossover rate CR."""

    F: float = 0.5
    CR: float = 0.9

    def __post_init__(self) -> None:
        super().__post_init__()
        _check(_finite(self.F) and 0 < self.F <= 2, f"DE scale F = {self.F!r} must be in (0, 2]")
        _check(
            _finite(self.CR) and 0 <= self.CR <= 1,
            f"DE crossover CR = {self.CR!r} must be in [0, 1]",
        )


@dataclass(frozen=True)
class PSOParams:
    """Particle swarm with inertia weight; velocities clamped to ±v_max (a fraction of the cube)."""

    pop: int = 100
    w: float = 0.729
    c1: float = 1.49445
    c2: float = 1.49445
    v_max: float = 0.2

    def __post_init__(self) -> None:
        _check(
            isinstance(self.pop, int) and not isinstance(self.pop, bool) and self.pop >= 4,
            f"population {self.pop!r} is too small; give a population of at least 4 (the paper uses 100)",
        )
        _check_swarm(self)


@dataclass(frozen=True)
class PSOBAParams(BAParams):
    """PSOBA: the bat algorithm's parameters plus the PSO move's."""

    w: float = 0.729
    c1: float = 1.49445
    c2: float = 1.49445
    v_max: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_swarm(self)


# ====================================================================== states
@dataclass(frozen=True, eq=False)
class BatState:
    """Bats: positions x, velocities v, fitness f, loudness A, pulse rate r, the best, iteration t.

    ``pending`` remembers what ``ask`` proposed, for ``tell`` (and PSOBA's particle positions).
    PSOBA adds its particles' velocities u and personal bests (pbest, pbest_f); the other
    algorithms leave them empty.
    """

    x: np.ndarray
    v: np.ndarray
    f: np.ndarray
    A: np.ndarray
    r: np.ndarray
    best_x: np.ndarray
    best_f: float
    t: int = 0
    u: np.ndarray | None = None
    pbest: np.ndarray | None = None
    pbest_f: np.ndarray | None = None
    pending: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SwarmState:
    x: np.ndarray
    v: np.ndarray
    pbest: np.ndarray
    pbest_f: np.ndarray
    best_x: np.ndarray
    best_f: float
    t: int = 0


def _bat_init(rng, x, f, p: BAParams, pso: bool = False) -> BatState:
    pop = x.shape[0]
    i = int(np.argmin(f))
    return BatState(
        x=x.copy(),
        v=np.zeros_like(x),
        f=f.copy(),
        A=np.full(pop, p.loudness0),
        r=np.full(pop, p.pulse0),
        best_x=x[i].copy(),
        best_f=float(f[i]),
        u=np.zeros_like(x) if pso else None,
        pbest=x.copy() if pso else None,
        pbest_f=f.copy() if pso else None,
    )


def _bat_global_move(rng, s: BatState, p: BAParams) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 13–15: frequency, velocity and position of every bat."""
    pop = s.x.shape[0]
    beta = rng.random((pop, 1))
    freq = p.f_min + (p.f_max - p.f_min) * beta  # Eq. 13: f_i = f_min + (f_max − f_min)·β
    v = s.v + (s.best_x - s.x) * freq  # Eq. 14: v_i ← v_i + (x* − x_i)·f_i  (towards the best)
    x_new = np.clip(s.x + v, 0.0, 1.0)  # Eq. 15: x_i ← x_i + v_i
    return x_new, v


def _local_walk(rng, s: BatState, n: int, p: BAParams) -> np.ndarray:
    """Eq. 16: x_new = x* + ε·mean(A), ε ~ U(−1, 1)^D (scaled by walk_scale to the cube)."""
    eps = rng.uniform(-1.0, 1.0, (n, s.x.shape[1]))
    return np.clip(s.best_x + p.walk_scale * eps * float(np.mean(s.A)), 0.0, 1.0)


def _bat_accept(rng, s: BatState, cand, fc, p: BAParams, greedy=None) -> BatState:
    """Eqs. 17–18: accept if rand < A_i and better; then A_i ← α·A_i, r_i ← r0·(1 − e^(−γt))."""
    pop = s.x.shape[0]
    better = fc <= s.f
    accept = better & (rng.random(pop) < s.A)
    if greedy is not None:  # DE's selection is greedy: a better trial is always kept
        accept = np.where(greedy, better, accept)
    t = s.t + 1
    x = np.where(accept[:, None], cand, s.x)
    f = np.where(accept, fc, s.f)
    A = np.where(accept, p.alpha * s.A, s.A)  # Eq. 17
    r = np.where(accept, p.pulse0 * (1.0 - math.exp(-p.gamma * t)), s.r)  # Eq. 18
    i = int(np.argmin(fc))
    best_x, best_f = (cand[i].copy(), float(fc[i])) if fc[i] <= s.best_f else (s.best_x, s.best_f)
    return replace(s, x=x, f=f, A=A, r=r, best_x=best_x, best_f=best_f, t=t, pending={})


# ====================================================================== BA
class BA:
    """Yang's bat algorithm, bats attracted to the best (MODEL.md on the sign)."""

    name = "ba"
    Params = BAParams

    @staticmethod
    def init(rng, x, f, p: BAParams) -> BatState:
        return _bat_init(rng, x, f, p)

    @staticmethod
    def ask(rng, s: BatState, p: BAParams):
        cand, v = _bat_global_move(rng, s, p)
        local = rng.random(s.x.shape[0]) > s.r  # if rand > r_i: local walk around the best
        if local.any():
            cand[local] = _local_walk(rng, s, int(local.sum()), p)
        return cand, replace(s, v=v)

    @staticmethod
    def tell(cand, fc, s: BatState, p: BAParams, rng) -> BatState:
        return _bat_accept(rng, s, cand, fc, p)


# ====================================================================== DEBA
class DEBA:
    """BA with its local branch replaced by DE/rand/1/bin and greedy selection."""

    name = "deba"
    Params = DEBAParams

    @staticmethod
    def init(rng, x, f, p: DEBAParams) -> BatState:
        return _bat_init(rng, x, f, p)

    @staticmethod
    def ask(rng, s: BatState, p: DEBAParams):
        pop, dim = s.x.shape
        cand, v = _bat_global_move(rng, s, p)
        de = rng.random(pop) > s.r
        idx = np.flatnonzero(de)
        if idx.size:
            # r1, r2, r3 distinct and different from i
            r = np.empty((idx.size, 3), dtype=np.intp)
            for k, i in enumerate(idx):
                choices = rng.choice(pop - 1, 3, replace=False)
                r[k] = choices + (choices >= i)
            mutant = s.x[r[:, 0]] + p.F * (
                s.x[r[:, 1]] - s.x[r[:, 2]]
            )  # v = x_r1 + F·(x_r2 − x_r3)
            cross = rng.random((idx.size, dim)) < p.CR  # binomial crossover with rate CR
            cross[np.arange(idx.size), rng.integers(0, dim, idx.size)] = True  # one gene at least
            cand[idx] = np.clip(np.where(cross, mutant, s.x[idx]), 0.0, 1.0)
        return cand, replace(s, v=v, pending={"de": de})

    @staticmethod
    def tell(cand, fc, s: BatState, p: DEBAParams, rng) -> BatState:
        return _bat_accept(rng, s, cand, fc, p, greedy=s.pending["de"])


# ====================================================================== PSO
class PSO:
    """Inertia-weight particle swarm."""

    name = "pso"
    Params = PSOParams

    @staticmethod
    def init(rng, x, f, p: PSOParams) -> SwarmState:
        i = int(np.argmin(f))
        return SwarmState(x.copy(), np.zeros_like(x), x.copy(), f.copy(), x[i].copy(), float(f[i]))

    @staticmethod
    def ask(rng, s: SwarmState, p: PSOParams):
        r1 = rng.random(s.x.shape)
        r2 = rng.random(s.x.shape)
        # Eq. 11: v ← w·v + c1·r1·(pbest − x) + c2·r2·(gbest − x), clamped to ±v_max
        v = np.clip(
            p.w * s.v + p.c1 * r1 * (s.pbest - s.x) + p.c2 * r2 * (s.best_x - s.x),
            -p.v_max,
            p.v_max,
        )
        x = np.clip(s.x + v, 0.0, 1.0)  # Eq. 12: x ← x + v
        return x, replace(s, x=x, v=v)

    @staticmethod
    def tell(cand, fc, s: SwarmState, p: PSOParams, rng) -> SwarmState:
        improved = fc < s.pbest_f
        pbest = np.where(improved[:, None], cand, s.pbest)
        pbest_f = np.where(improved, fc, s.pbest_f)
        i = int(np.argmin(pbest_f))
        best_x, best_f = (
            (pbest[i].copy(), float(pbest_f[i])) if pbest_f[i] <= s.best_f else (s.best_x, s.best_f)
        )
        return replace(s, pbest=pbest, pbest_f=pbest_f, best_x=best_x, best_f=best_f, t=s.t + 1)


# ====================================================================== PSOBA
class PSOBA:
    """The paper's particle-swarm bat algorithm (Steps 1–7 of §3.3).

    Beside the bats runs a particle swarm with individuals of its own (the paper: "particle swarm
    algorithms have their individuals and better solutions to replace the inferior bat
    individuals"), started from the initial bat population, with its own velocities and personal
    bests, and the global best shared with the bats.

    Step 3: every bat moves by Eqs. 13–15. Step 4: with probability 1 − r_i bat i searches
    locally instead: ① the Eq. 16 walk around the best, ② particle i makes one PSO move
    (Eqs. 11–12) from its own position towards its personal best and the global best, ③ the one
    of lower fitness is the bat's candidate. Step 5: the loudness test accepts it or keeps the old
    position (A_i, r_i update on acceptance). Step 6: personal and global bests. The particles move
    whether or not the bats accept, as in PSO. A local-search bat costs two evaluations, the
    others one: ``nfev`` counts them.
    """

    name = "psoba"
    Params = PSOBAParams

    @staticmethod
    def init(rng, x, f, p: PSOBAParams) -> BatState:
        s = _bat_init(rng, x, f, p, pso=True)
        return replace(s, pending={"px": x.copy()})  # the particles' positions

    @staticmethod
    def ask(rng, s: BatState, p: PSOBAParams):
        pop, dim = s.x.shape
        cand, v = _bat_global_move(rng, s, p)  # Step 3
        local = rng.random(pop) > s.r  # Step 4: rand > r_i
        idx = np.flatnonzero(local)
        px = s.pending["px"]
        u = s.u
        moved = np.empty((0, dim))
        if idx.size:
            cand[idx] = _local_walk(rng, s, idx.size, p)  # ① Eq. 16
            xi = px[idx]
            r1 = rng.random((idx.size, dim))
            r2 = rng.random((idx.size, dim))
            # ② Eq. 11: u ← w·u + c1·r1·(pbest − x) + c2·r2·(x* − x), clamped; Eq. 12: x ← x + u
            ui = np.clip(
                p.w * s.u[idx] + p.c1 * r1 * (s.pbest[idx] - xi) + p.c2 * r2 * (s.best_x - xi),
                -p.v_max,
                p.v_max,
            )
            moved = np.clip(xi + ui, 0.0, 1.0)
            u = s.u.copy()
            u[idx] = ui
            px = px.copy()
            px[idx] = moved
        return np.vstack([cand, moved]), replace(s, v=v, u=u, pending={"px": px, "local": idx})

    @staticmethod
    def tell(cand_all, fc_all, s: BatState, p: PSOBAParams, rng) -> BatState:
        pop = s.x.shape[0]
        idx = s.pending["local"]
        px = s.pending["px"]
        cand = cand_all[:pop].copy()
        fc = fc_all[:pop].copy()
        pbest, pbest_f = s.pbest, s.pbest_f
        if idx.size:
            x_pso, f_pso = cand_all[pop:], fc_all[pop:]
            take = f_pso < fc[idx]  # ③ the lower fitness is the local-search result
            cand[idx[take]] = x_pso[take]
            fc[idx[take]] = f_pso[take]
            # Step 6: the particles' personal bests
            better = f_pso < pbest_f[idx]
            pbest, pbest_f = pbest.copy(), pbest_f.copy()
            pbest[idx[better]] = x_pso[better]
            pbest_f[idx[better]] = f_pso[better]
        s = _bat_accept(rng, replace(s, pbest=pbest, pbest_f=pbest_f), cand, fc, p)  # Step 5
        j = int(np.argmin(fc_all))
        if fc_all[j] <= s.best_f:  # Step 6: the global best, from every evaluated point
            s = replace(s, best_x=cand_all[j].copy(), best_f=float(fc_all[j]))
        return replace(s, pending={"px": px})


ALGORITHMS: dict[str, type] = {a.name: a for a in (BA, DEBA, PSO, PSOBA)}


def get_algorithm(name: str):
    try:
        return ALGORITHMS[name.lower()]
    except KeyError:
        raise InputError(
            f"unknown algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}"
        ) from None


# ====================================================================== driver
@dataclass(frozen=True, eq=False)
class OptimResult:
    """Outcome of :func:`minimize` (field names after scipy.optimize.OptimizeResult).

    Attributes:
        x: (D,) best point found; fun: its fitness.
        nit: iterations run; nfev: objective evaluations (points, initial population included).
        history: (nit + 1,) best-so-far fitness after the initial population and each iteration.
        final_iteration: the iteration at which the best last improved (0: never after init).
        seed: the seed the rng was made from, where known; algorithm, params: what ran.
        message: why it stopped; success: whether the best is finite.
        time_s: wall time of the run.
    """

    x: np.ndarray
    fun: float
    nit: int
    nfev: int
    history: np.ndarray
    final_iteration: int
    algorithm: str
    params: Any
    seed: Any
    message: str
    success: bool
    time_s: float


def _safe(f: np.ndarray, n: int) -> np.ndarray:
    f = np.asarray(f, dtype=np.float64).reshape(-1)
    if f.shape != (n,):
        raise ValueError(f"the objective returned {f.shape[0]} values for {n} points")
    return np.where(np.isnan(f), np.inf, f)  # NaN is worse than anything, in one place


def minimize(
    objective: Callable[[np.ndarray], np.ndarray],
    dim: int,
    algorithm: str = "psoba",
    params: Any = None,
    *,
    iterations: int = 50,
    rng: np.random.Generator | int | None = None,
    callback: Callable[[int, float], None] | None = None,
    init: Callable[[np.random.Generator, int], np.ndarray] | None = None,
) -> OptimResult:
    """Minimise a vectorised objective over the unit cube [0, 1]^dim.

    Args:
        objective: maps (m, dim) points to (m,) fitness values.
        algorithm: ``ba``, ``deba``, ``pso`` or ``psoba``.
        params: the algorithm's parameter dataclass (its defaults: the paper's).
        iterations: number of iterations (the paper: 50).
        rng: a Generator, or a seed for ``np.random.default_rng``.
        callback: called as callback(iteration, best_so_far) after each iteration.
        init: draws the initial population as init(rng, pop) -> (pop, dim) points of the cube;
            uniform over the cube by default.
    """
    alg = get_algorithm(algorithm)
    if params is None:
        params = alg.Params()
    if not isinstance(params, alg.Params):
        raise InputError(f"{alg.name} takes {alg.Params.__name__}, not {type(params).__name__}")
    if (
        isinstance(iterations, bool)
        or not isinstance(iterations, int | np.integer)
        or iterations < 1
    ):
        raise InputError(
            f"iterations = {iterations!r} must be a whole number ≥ 1 (the paper uses 50)"
        )
    if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < 1:
        raise InputError(f"dimension {dim!r} must be a whole number ≥ 1")
    seed = rng if isinstance(rng, int | np.integer) else None
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    t0 = time.perf_counter()
    x0 = (
        rng.random((params.pop, dim))
        if init is None
        else np.clip(np.asarray(init(rng, params.pop), float), 0.0, 1.0)
    )
    if x0.shape != (params.pop, dim):
        raise ValueError(f"init returned shape {x0.shape}, expected {(params.pop, dim)}")
    f0 = _safe(objective(x0), params.pop)
    nfev = params.pop
    state = alg.init(rng, x0, f0, params)
    history = [state.best_f]
    last = 0
    for it in range(1, iterations + 1):
        cand, state = alg.ask(rng, state, params)
        fc = _safe(objective(cand), cand.shape[0])
        nfev += cand.shape[0]
        state = alg.tell(cand, fc, state, params, rng)
        if state.best_f < history[-1]:
            last = it
        history.append(state.best_f)
        if callback is not None:
            callback(it, state.best_f)
    success = bool(np.isfinite(state.best_f))
    return OptimResult(
        x=state.best_x.copy(),
        fun=float(state.best_f),
        nit=iterations,
        nfev=nfev,
        history=np.array(history),
        final_iteration=last,
        algorithm=alg.name,
        params=params,
        seed=seed,
        message=f"maximum number of iterations ({iterations}) reached"
        if success
        else "no finite fitness found",
        success=success,
        time_s=time.perf_counter() - t0,
    )
