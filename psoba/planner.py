"""plan(scene, algorithm, params, rng) -> Plan: the whole planning stage.

Decode (encoding), cost (cost), optimise (optim), smooth (bspline): the node path the optimiser
found, its smoothed curve, the cost terms of both, whether the smoothed curve is feasible (clear of
obstacles; ``manoeuvre_ok``: within the pitch, turn and segment limits) and, if not, why and where.

Constraints (``PlanParams.constraints``, docs/model.md): ``soft``, the default of the library
and the paper's method, every limit a graded penalty in the cost; ``hard``, candidates compared
by Deb's feasibility rules on the total violation (``psoba.optim.rules``, ``CostModel.evaluate``)
with the obstacles kept ``obstacle_margin_m`` away, a best path that still breaks a limit on its
flown curve repaired (``psoba.repair``). The command line's default is hard.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .blocked import blocking
from .bspline import SplineBasis, arc_length
from .constraints import Breach, Limits, measure
from .cost import CostModel, CostParams, CostWeights, Violation
from .dense import checked_points
from .encoding import Encoding, random_paths
from .errors import InputError, require_in, require_int
from .manoeuvre import curve_manoeuvres, plane_spacing_m
from .optim import get_algorithm, minimize
from .repair import RepairParams, repair
from .scene import Scene

NODES_DEFAULT = 50  # the paper's n
# The range of every whole number of PlanParams (low, high, why): checked when it is made.
PLAN_RANGES: dict[str, tuple[int, int, str]] = {
    "n_nodes": (2, 1000, "the paper uses 50"),
    "pop": (4, 10_000, "at least 4 for the algorithms' moves; the paper uses 100"),
    "iterations": (1, 10_000, "the paper uses 50"),
    "curve_samples": (2, 100_000, "the default is 1000"),
}
CORRIDOR_MAX = 10.0  # half-width of the search, in |SE_h|; it is clipped to the terrain anyway
MAX_EVALUATIONS = 1_000_000  # pop × iterations: 200 × the paper's 100 × 50, minutes of search
MEMORY_BUDGET = 2 * 2**30  # bytes of working memory a plan may take
COST_SAMPLES_MAX = 2000  # the most samples the cost evaluates a path on (cost.CostModel)
CONSTRAINT_MODES = ("soft", "hard")
# The margin kept from every obstacle with hard constraints when none is given: the rotor
# radius of the larger built-in vehicle (m300class, 0.71 m; the F450's is 0.35 m) and a little
# more: the flown checks measure an obstacle's distance from the rotor tips.
OBSTACLE_MARGIN_M = 1.0


def working_memory(n_nodes: int, pop: int, curve_samples: int, threats: int = 0) -> float:
    """Bytes a plan allocates at most: 55 float64 per cost sample of every path of the
    population (``COST_SAMPLES_MAX`` samples at most) and 2 more per threat source, the
    (n + 2)² identity and Greville bases, the four samples × (n + 2) basis matrices of the
    cost's and the output curve, and the optimiser's pop × 2n state. Measured with tracemalloc
    at 2000 samples, a plan takes 85–95 % of it (2 and 22 threats, population 100 and 1000)."""
    c = n_nodes + 2
    return 8.0 * (
        (55 + 2 * threats) * pop * COST_SAMPLES_MAX
        + 3 * c * c
        + 4 * (COST_SAMPLES_MAX + curve_samples) * c
        + 40 * pop * n_nodes
    )


def require_memory(n_nodes: int, params: PlanParams, threats: int = 0) -> None:
    """Raise InputError when a plan would need more than ``MEMORY_BUDGET`` (working_memory)."""
    need = working_memory(n_nodes, params.pop, params.curve_samples, threats)
    if need > MEMORY_BUDGET:
        raise InputError(
            f"{n_nodes} nodes, population {params.pop} and {params.curve_samples} curve samples "
            f"need about {need / 2**30:.1f} GiB of working memory (population × "
            f"{COST_SAMPLES_MAX} cost samples, (n + 2)² bases), more than the "
            f"{MEMORY_BUDGET / 2**30:g} GiB a plan may take; give a smaller population or fewer nodes"
        )


def _require_whole(value, name: str, low: int, high: int, hint: str) -> None:
    """require_int with an upper end: a whole number from ``low`` to ``high``."""
    message = f"{name} = {value!r} must be a whole number from {low} to {high} ({hint})"
    try:
        require_int(value, name, low)
    except InputError:
        value = math.inf
    if value > high:
        raise InputError(message) from None


@dataclass(frozen=True)
class PlanParams:
    """Everything that shapes a plan. Defaults are the paper's: n = 50, population 100, 50 iterations.

    Attributes:
        n_nodes: free nodes n (the search space has 2n dimensions); None (default): chosen from
            the route, 50 unless the mission is too short for 50 (:func:`node_count`).
        pop: population (bats or particles).
        iterations: optimiser iterations (the budget unless ``max_evaluations`` is given).
        max_evaluations: if given, the budget is this many evaluated paths instead (the initial
            population's included; iterations run while the next one fits, see ``minimize``).
        weights, cost: the cost's weights and constants (cost.py).
        smooth: compute fitness on the smoothed curve (default) or on the node polyline.
        degree: B-spline degree.
        corridor: lateral half-width of the search, as a fraction of |SE| (encoding.py).
        curve_samples: samples of the output curve.
        algorithm_params: optional parameter dataclass of the algorithm (its pop is replaced by ``pop``).
        constraints: ``"soft"`` (default: graded penalties, the paper's method) or ``"hard"``
            (the feasibility rules, the size margin and the repair; docs/model.md).
        obstacle_margin_m: how far every obstacle (building, no-fly zone, threat radius) is
            kept from the path's centre line; None: 0 with soft constraints (the paper's point
            vehicle), ``OBSTACLE_MARGIN_M`` (1 m) with hard ones (:attr:`margin_m`).
        repair: the repair's budget (``psoba.repair.RepairParams``), used with hard
            constraints; None: no repair.

    Every number has a range (``PLAN_RANGES``, ``CORRIDOR_MAX``), and together they must fit
    ``MAX_EVALUATIONS`` and ``MEMORY_BUDGET`` (:func:`working_memory`).
    """

    n_nodes: int | None = None
    pop: int = 100
    iterations: int = 50
    max_evaluations: int | None = None
    weights: CostWeights = field(default_factory=CostWeights)
    cost: CostParams = field(default_factory=CostParams)
    smooth: bool = True
    degree: int = 3
    corridor: float = 0.5
    curve_samples: int = 1000
    algorithm_params: Any = None
    constraints: str = "soft"
    obstacle_margin_m: float | None = None
    repair: RepairParams | None = field(default_factory=RepairParams)

    @property
    def margin_m(self) -> float:
        """The obstacle margin in use: ``obstacle_margin_m``, or its default for the mode."""
        if self.obstacle_margin_m is not None:
            return float(self.obstacle_margin_m)
        return OBSTACLE_MARGIN_M if self.constraints == "hard" else 0.0

    def __post_init__(self) -> None:
        if self.constraints not in CONSTRAINT_MODES:
            raise InputError(
                f"constraints = {self.constraints!r} must be soft or hard (soft: the paper's "
                "graded penalties; hard: the feasibility rules and the repair)"
            )
        if self.obstacle_margin_m is not None:
            require_in(self.obstacle_margin_m, "obstacle_margin_m", 0.0, 1000.0)
        if self.repair is not None and not isinstance(self.repair, RepairParams):
            raise InputError(f"repair takes RepairParams or None, not {type(self.repair).__name__}")
        label = {"n_nodes": "number of nodes n", "pop": "population"}
        for key, (low, high, why) in PLAN_RANGES.items():
            v = getattr(self, key)
            if key != "n_nodes" or v is not None:
                _require_whole(v, label.get(key, key), low, high, why)
        if self.max_evaluations is not None:
            _require_whole(
                self.max_evaluations,
                "max_evaluations",
                self.pop,
                MAX_EVALUATIONS,
                f"at least the population, {self.pop}",
            )
        if not isinstance(self.smooth, bool):
            raise InputError(f"smooth = {self.smooth!r} must be true or false")
        require_in(self.corridor, "corridor", 0.0, CORRIDOR_MAX, open_low=True, hint="of |SE|")
        if self.max_evaluations is None and self.pop * self.iterations > MAX_EVALUATIONS:
            raise InputError(
                f"population {self.pop} × {self.iterations} iterations is "
                f"{self.pop * self.iterations:,} path evaluations, more than the "
                f"{MAX_EVALUATIONS:,} a plan may take (200 × the paper's 100 × 50); "
                "give a smaller population or fewer iterations"
            )
        # the least any scene needs (without threats); node_count checks again with the scene's
        require_memory(NODES_DEFAULT if self.n_nodes is None else self.n_nodes, self)


def shortest_segment_m(scene: Scene, n_nodes: int, degree: int = 3, smooth: bool = True) -> float:
    """The shortest segment (Eq. 7) any path of ``n_nodes`` nodes can have in ``scene``.

    Nodes stand on planes a fixed distance apart along the track (encoding.py), so a segment of
    the manoeuvre polyline is at least as long as its along-track part, which no lateral or
    vertical offset changes: the planes' spacing |SE_h|/(n + 1) for the node polyline, and for
    the smoothed curve at the nodes' Greville abscissae the least spacing of those points along
    the track (0.85 of the planes' for a cubic: its first and last segments are the shortest).
    """
    m = scene.mission
    span = math.dist(m.takeoff_m[:2], m.landing_m[:2]) / (n_nodes + 1)
    if not smooth:
        return span
    c = n_nodes + 2
    along = SplineBasis.at(c, degree, SplineBasis.greville(c, degree)) @ np.arange(c, dtype=float)
    return span * float(np.diff(along).min())


def node_count(scene: Scene, params: PlanParams) -> tuple[int, str]:
    """The number of nodes to plan with, and why when it is not the one asked for or the paper's.

    With ``params.n_nodes`` None: 50, or, when the mission is too short for 50 nodes to keep
    every segment at the minimum segment length (:func:`shortest_segment_m`), the most that do.
    A number given that is too many is refused with the number that works. The plan's working
    memory is checked with the scene's threats (:func:`require_memory`).
    """
    l_min = params.cost.min_segment_m

    def fits(n: int) -> bool:
        return shortest_segment_m(scene, n, params.degree, params.smooth) >= l_min - 1e-9

    asked = params.n_nodes
    n = NODES_DEFAULT if asked is None else asked
    shortest = shortest_segment_m(scene, n, params.degree, params.smooth)
    if shortest >= l_min - 1e-9:
        require_memory(n, params, len(scene.threats))
        return n, ""
    # the shortest segment is nearly proportional to 1/(n + 1): start there, then step
    most = max(2, min(n - 1, math.floor(shortest * (n + 1) / l_min) - 1))
    while most >= 2 and not fits(most):
        most -= 1
    while 2 <= most < n - 1 and fits(most + 1):
        most += 1
    m = scene.mission
    gap = math.dist(m.takeoff_m[:2], m.landing_m[:2])
    why = (
        f"the take-off and landing points are {gap:.1f} m apart, so with {n} nodes a segment can "
        f"be as short as {shortest:.2f} m, under the {l_min:g} m minimum segment length (Eq. 7)"
    )
    if most < 2:
        raise InputError(
            f"the mission is too short to plan: {why}, and even 2 nodes are too many; "
            "move the goal further from the start"
        )
    if asked is not None:
        raise InputError(
            f"{n} nodes are too many for this mission: {why}; give at most {most} nodes, or "
            "leave the number out to have it chosen"
        )
    require_memory(most, params, len(scene.threats))
    return most, f"{most} nodes, not the paper's {NODES_DEFAULT}: {why}"


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned path and everything known about it.

    Attributes:
        nodes: (n+2, 3) node path S, P_1 … P_n, E (local ENU metres).
        curve: (curve_samples, 3) the smoothed curve.
        manoeuvre_polyline: (K, 3) the smoothed curve, densely, on which the pitch and turn
            limits (Eqs. 5–6) were measured: 32 points per knot span, and a pair of points
            10⁻⁶ apart in u over each steepest tangent, so that its steepest chord is the curve's
            steepest tangent (``psoba.manoeuvre.curve_manoeuvres``).
        cost: fitness of the nodes as optimised (on the smoothed curve by default).
        terms_raw: cost terms of the node polyline; terms_smoothed: of the smoothed curve.
        feasible: the smoothed curve (all ``curve_samples`` points of it) breaks no hard
            constraint; violations: those it breaks.
        manoeuvre_ok: no turn, pitch or segment limit (``params.cost``) is exceeded on the
            smoothed curve, which is what is flown (whatever geometry the fitness was computed on).
        length_m: arc length of the smoothed curve (the track length of the paper's tables).
        max_turn_deg, max_pitch_deg: of the smoothed curve: its steepest tangent, and its largest
            turn over one segment's length (``psoba.manoeuvre``).
        plan_time_s: optimiser wall time; iterations, final_iteration, nfev, history,
            nfev_history: as OptimResult.
        seed: what the rng was made from (None if a Generator was passed).
        message: a sentence for people.
        nodes_note: why ``params.n_nodes`` is not the paper's 50 when it was chosen from the
            route (:func:`node_count`); empty otherwise.
        violation: the total violation of the flown curve (``psoba.constraints.measure``: the
            clearance, the ceiling, the obstacles with ``params.margin_m``, Eqs. 5–7), 0 when it
            keeps every limit; violation_terms: per constraint; breaches: those it breaks.
        violation_before: the same of the optimiser's best, before any repair.
        repaired: a repair brought the violation to 0; repair_nfev, repair_time_s: the paths
            the repair's cost evaluated and its wall time (0 when no repair ran, that is with
            soft constraints or a best path within every limit); repair_message: what it did,
            or why it could not.
        violation_history: (nit + 1,) the optimiser's best's violation by iteration (zeros
            with soft constraints).
    """

    scene_name: str
    algorithm: str
    seed: Any
    params: PlanParams
    nodes: np.ndarray
    curve: np.ndarray
    manoeuvre_polyline: np.ndarray
    cost: float
    terms_raw: dict[str, float]
    terms_smoothed: dict[str, float]
    feasible: bool
    violations: tuple[Violation, ...]
    manoeuvre_ok: bool
    length_m: float
    max_turn_deg: float
    max_pitch_deg: float
    plan_time_s: float
    iterations: int
    final_iteration: int
    nfev: int
    history: np.ndarray
    message: str
    nodes_note: str = ""
    nfev_history: np.ndarray | None = None
    violation: float = 0.0
    violation_terms: dict[str, float] = field(default_factory=dict)
    breaches: tuple[Breach, ...] = ()
    violation_before: float = 0.0
    repaired: bool = False
    repair_nfev: int = 0
    repair_time_s: float = 0.0
    repair_message: str = ""
    violation_history: np.ndarray | None = None


def _seeded(x0: np.ndarray, enc: Encoding, warm: np.ndarray | None) -> np.ndarray:
    """The initial population ``x0`` with its first member the warm start's nodes, if any."""
    if warm is None:
        return x0
    warm = np.asarray(warm, dtype=float)
    if warm.shape != (enc.n_nodes + 2, 3):
        raise InputError(f"warm_start has shape {warm.shape}, not the ({enc.n_nodes + 2}, 3) nodes")
    x0[0] = enc.encode(warm[None])[0]
    return x0


def _floats(terms: dict[str, np.ndarray]) -> dict[str, float]:
    return {k: bool(v) if k in ("feasible", "manoeuvre_ok") else float(v) for k, v in terms.items()}


def plan(
    scene: Scene,
    algorithm: str = "psoba",
    params: PlanParams | None = None,
    rng: np.random.Generator | int | None = None,
    callback=None,
    warm_start: np.ndarray | None = None,
) -> Plan:
    """Plan a path from the scene's start to its goal.

    Args:
        scene: the scene.
        algorithm: ``psoba`` (default), ``ba``, ``deba`` or ``pso``.
        params: :class:`PlanParams` (defaults: the paper's).
        rng: a Generator or a seed.
        callback: passed to the optimiser, called as callback(iteration, best_so_far).
        warm_start: (n+2, 3) nodes of an earlier plan: the initial population's first member.
    """
    params = params or PlanParams()
    n_nodes, nodes_note = node_count(scene, params)
    params = replace(params, n_nodes=n_nodes)
    alg = get_algorithm(algorithm)
    ap = params.algorithm_params or alg.Params()
    if not isinstance(ap, alg.Params):
        raise InputError(f"{alg.name} takes {alg.Params.__name__}, not {type(ap).__name__}")
    ap = replace(ap, pop=params.pop)
    enc = Encoding(scene, params.n_nodes, corridor=params.corridor)
    model = CostModel(
        scene,
        params.n_nodes,
        params.weights,
        params.cost,
        smooth=params.smooth,
        degree=params.degree,
        obstacle_margin_m=params.margin_m,
    )
    raw_model = replace(model, smooth=False) if params.smooth else model
    smooth_model = model if params.smooth else replace(model, smooth=True)
    # the scene's own constraints (no margin) decide ``feasible`` and name the violations
    scene_model = replace(smooth_model, obstacle_margin_m=0.0) if params.margin_m else smooth_model
    seed = rng if isinstance(rng, int | np.integer) else None
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)

    hard = params.constraints == "hard"
    objective = model.evaluate if hard else model
    limits = {"max_pitch_deg": params.cost.max_pitch_deg, "max_turn_deg": params.cost.max_turn_deg}
    res = minimize(
        lambda x: objective(enc.decode(x)),
        enc.dim,
        alg.name,
        ap,
        iterations=params.iterations if params.max_evaluations is None else None,
        max_evaluations=params.max_evaluations,
        rng=gen,
        callback=callback,
        init=lambda g, pop: _seeded(random_paths(enc, g, pop, **limits), enc, warm_start),
    )
    nodes = enc.decode(res.x)
    cost = res.fun
    basis = SplineBasis.build(params.n_nodes + 2, params.degree, params.curve_samples)
    curve = basis.curve(nodes)
    # the manoeuvre limits are judged on the curve, its tangents, not the optimiser's samples
    spacing = plane_spacing_m(scene, params.n_nodes)
    cm = curve_manoeuvres(nodes, params.degree, spacing)
    lim = Limits.of(scene, params.cost, params.margin_m, spacing)
    before = measure(scene, curve, cm, lim)
    after, fixed = before, None
    if hard and params.repair is not None and not before.ok:
        fixed = repair(scene, enc, model, nodes, lim, params.repair, params.curve_samples)
        if fixed.nodes is not nodes and fixed.after.total < before.total:
            nodes, after = fixed.nodes, fixed.after
            curve = basis.curve(nodes)
            cm = curve_manoeuvres(nodes, params.degree, spacing)
            cost = float(model(nodes[None])[0])
    t_raw = _floats(raw_model.terms(nodes))
    t_smooth = _floats(smooth_model.terms(nodes))
    violations = tuple(scene_model.violations_on(checked_points(curve, scene)))  # and between
    cp = params.cost
    feasible = not violations
    man_ok = cm.within(cp.max_pitch_deg, cp.max_turn_deg, cp.min_segment_m)
    if feasible:  # clear of every obstacle; the pitch and turn limits are the checks' to judge
        msg = f"feasible path of {arc_length(curve):.1f} m found by {alg.name.upper()}"
        msg += "" if man_ok else ", clear of every obstacle but not within the manoeuvre limits"
    else:
        msg = (
            f"no feasible path found by {alg.name.upper()} in {res.nit} iterations: the best "
            f"smoothed path is " + "; ".join(str(v) for v in violations)
        )
    if hard:
        if fixed is not None:
            msg += f"; {fixed.message}"
        elif feasible:
            msg += f", within every limit (obstacles {params.margin_m:g} m away)"
    msg += f"; {blocking(enc, after, msg)}" if not feasible and after.breaches else ""
    return Plan(
        scene_name=scene.name,
        algorithm=alg.name,
        seed=seed,
        params=params,
        nodes=nodes,
        curve=curve,
        manoeuvre_polyline=cm.polyline,
        cost=cost,
        terms_raw=t_raw,
        terms_smoothed=t_smooth,
        feasible=feasible,
        violations=violations,
        manoeuvre_ok=man_ok,
        length_m=float(arc_length(curve)),
        max_turn_deg=cm.max_turn_deg,
        max_pitch_deg=cm.max_pitch_deg,
        plan_time_s=res.time_s, iterations=res.nit, final_iteration=res.final_iteration,
        nfev=res.nfev, history=res.history, message=msg, nodes_note=nodes_note,
        nfev_history=res.nfev_history, violation=after.total, violation_terms=dict(after.terms),
        breaches=after.breaches, violation_before=before.total,
        repaired=fixed is not None and fixed.repaired,
        repair_nfev=0 if fixed is None else fixed.nfev,
        repair_time_s=0.0 if fixed is None else fixed.time_s,
        repair_message="" if fixed is None else fixed.message,
        violation_history=res.violation_history,
    )  # fmt: skip
