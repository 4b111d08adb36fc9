"""Repair: pull a path that still breaks a limit back inside, by a local constrained optimisation
of its B-spline's control points (docs/model.md, "Repair").

The variables are the free nodes' lateral offsets and altitudes on their planes (the encoding's
2n numbers, in metres over ℓ = L0/100, within the encoding's bounds); the objective is the plan's
cost J (its gradient by forward differences, the 2n + 1 paths evaluated as one population); the
constraints are vector inequalities g ≥ 0 on the flown curve, with exact Jacobians through the
curve's basis matrices:

    terrain   (h_j − d_min − b) / ℓ                  at the output curve's samples
    ceiling   (h_max − h_j − b) / ℓ                  and (z_max − z_j − b) / ℓ under a service
                                                     ceiling above sea level
    obstacles (d_j − margin − b) / ℓ                  d_j the signed distance to buildings,
                                                     no-fly zones, threat radii
    pitch     tan θ'·|C'_h(u)| − |C'_z(u)|            at 32 parameters per knot span
    turn      cos ∠(C'_h(u), C'_h(u*)) − cos φ'        u* one segment Δ of track ahead of u
    segment   (l_i − l_min − b') / l_min              Eq. 7

with b = 10⁻⁴·L0, b' = 10⁻³·l_min and the angle limits aimed at ``inside_deg`` inside
(θ' = θ_max − 0.25°, φ' = φ_max − 0.25°), so that what the solver leaves within its own
tolerance passes the checks. Only the constraints within a band of being active enter a round
(``band``); each round ends with the plan's own measure on the dense curve
(``psoba.constraints.measure``), and another round starts from there with the constraints near
the new path, up to ``rounds``. The solver is SciPy's SLSQP, bounded in iterations, in the paths
the cost evaluates and in wall time (``RepairParams``); the result is the best path seen by the
feasibility rules (the smaller violation, then the lower cost), never worse than the start.

When it cannot, it says why: the constraints still broken, where and by how much, and, when no
path can meet them at all, the reason (:func:`impossible`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from .blocked import impossible
from .bspline import SplineBasis
from .constraints import Limits, Measure, measure, obstacle_distances
from .cost import CostModel
from .encoding import Encoding
from .errors import InputError, require_int, require_numbers
from .manoeuvre import curve_manoeuvres

PER_SPAN = 32  # the derivative's parameters per knot span, as psoba.manoeuvre samples the curve


@dataclass(frozen=True)
class RepairParams:
    """The repair's budget and tolerances.

    Attributes:
        max_iterations: SLSQP iterations in one round.
        rounds: rounds at most (each: the constraints near the path, a solve, the dense measure).
        max_evaluations: paths the cost may evaluate in all (its gradients' included).
        max_time_s: wall time; the solve stops at the first evaluation past it.
        inside_deg: how far inside the pitch and turn limits the constraints aim.
        band: a constraint enters a round when it is within this of active: ``band`` ℓ for
            distances and ``band`` l_min for segments; band_deg: degrees, for the angles.
        polish: run SLSQP to its own convergence; otherwise (default) a round stops at the
            first iterate that keeps every constraint and costs no more than the round's start.
    """

    max_iterations: int = 60
    rounds: int = 4
    max_evaluations: int = 40_000
    max_time_s: float = 60.0
    inside_deg: float = 0.25
    band: float = 2.0
    band_deg: float = 8.0
    polish: bool = False

    def __post_init__(self) -> None:
        require_int(self.max_iterations, "repair max_iterations", 1)
        require_int(self.rounds, "repair rounds", 1)
        require_int(self.max_evaluations, "repair max_evaluations", 1)
        require_numbers(self, ("max_time_s", "band", "band_deg"), positive=True, label="repair")
        require_numbers(self, ("inside_deg",), label="repair")
        if not isinstance(self.polish, bool):
            raise InputError(f"repair polish = {self.polish!r} must be true or false")


@dataclass(frozen=True, eq=False)
class RepairResult:
    """What a repair did: the nodes it ends with (the start's when it found nothing better), the
    dense measure before and after, whether the path keeps every limit now (``repaired``), the
    paths the cost evaluated (``nfev``), SLSQP's iterations (``nit``), the rounds and the wall
    time, and a sentence: what changed, or why it could not."""

    nodes: np.ndarray
    before: Measure
    after: Measure
    nfev: int
    nit: int
    rounds: int
    time_s: float
    message: str

    @property
    def repaired(self) -> bool:
        return self.after.ok


class _Stop(Exception):
    """The budget of evaluations or of time ran out."""


class _Inside(Exception):
    """An iterate keeps every constraint of the round and costs no more than the round's start."""


class _Stalled(Exception):
    """An iteration left the round's violation where it was (``stalled``)."""


STALL_REL = 1e-6  # an iteration that changes the round's violation by less than this of it …
STALL_FLOOR = 1e-6  # … while it is above this (the constraints' units) makes no progress


def stalled(before: float, now: float) -> bool:
    """No progress on the violation: the round's violation (the sum of its constraints' shortfalls
    below 0) changed by less than ``STALL_REL`` of itself in one iteration, while above
    ``STALL_FLOOR`` (below it, what is left is rounding, which SLSQP's next iterate may clear)."""
    return before > STALL_FLOOR and abs(now - before) <= STALL_REL * before


class _Problem:
    """The repair's variables, objective and constraints for one path (module docstring)."""

    def __init__(self, scene, enc, model: CostModel, lim: Limits, rp: RepairParams, curve_n):
        self.scene, self.enc, self.model, self.lim, self.rp = scene, enc, model, lim, rp
        n = enc.n_nodes
        c = n + 2
        deg = model.degree
        self.ell = lim.L0 / 100.0
        self.B = SplineBasis.build(c, deg, curve_n).B[1:-1]  # the fixed ends are no constraint
        spans = c - min(deg, c - 1)
        d = SplineBasis.build(c, deg, PER_SPAN * spans + 1)
        self.D = d.dB[0]
        self.G = SplineBasis.at(c, deg, SplineBasis.greville(c, deg))
        self.lo = np.concatenate([enc.lat_lo, np.full(n, enc.z_lo)]) / self.ell
        self.hi = np.concatenate([enc.lat_hi, np.full(n, enc.z_hi)]) / self.ell
        self.nfev = 0
        self.t0 = time.perf_counter()
        self._cache: dict[bytes, float] = {}

    # ------------------------------------------------------------ the variables
    def nodes(self, q: np.ndarray) -> np.ndarray:
        """(..., n+2, 3) paths of variables q (..., 2n)."""
        e, n = self.enc, self.enc.n_nodes
        q = np.asarray(q, float) * self.ell
        xy = e.base + q[..., :n, None] * e.lateral
        inner = np.concatenate([xy, q[..., n:, None]], axis=-1)
        shape = (*q.shape[:-1], 1, 3)
        return np.concatenate(
            [np.broadcast_to(e.start, shape), inner, np.broadcast_to(e.goal, shape)], axis=-2
        )

    def variables(self, nodes: np.ndarray) -> np.ndarray:
        e = self.enc
        inner = np.asarray(nodes, float)[1:-1]
        lat = (inner[:, :2] - e.base) @ e.lateral
        return np.clip(np.concatenate([lat, inner[:, 2]]) / self.ell, self.lo, self.hi)

    def _jac(self, basis_rows: np.ndarray, grad: np.ndarray) -> np.ndarray:
        """∂g/∂q (m, 2n) of pointwise constraints with gradients ``grad`` (m, 3) in space, at
        points basis_rows @ nodes (basis_rows (m, n+2))."""
        inner = basis_rows[:, 1:-1]
        lat = grad[:, :2] @ self.enc.lateral
        return np.hstack([inner * lat[:, None], inner * grad[:, 2:3]]) * self.ell

    # ------------------------------------------------------------ objective
    def _spend(self, paths: int) -> None:
        self.nfev += paths
        if (
            self.nfev > self.rp.max_evaluations
            or time.perf_counter() - self.t0 > self.rp.max_time_s
        ):
            raise _Stop

    def cost(self, q: np.ndarray) -> float:
        key = q.tobytes()
        if key not in self._cache:
            self._spend(1)
            self._cache[key] = float(self.model(self.nodes(q)[None])[0])
        return self._cache[key]

    def gradient(self, q: np.ndarray) -> np.ndarray:
        h = 1e-6 * max(1.0, float(np.abs(q).max()))
        qs = np.vstack([q, q + h * np.eye(len(q))])
        self._spend(len(qs))
        f = self.model(self.nodes(qs))
        self._cache[q.tobytes()] = float(f[0])
        return (f[1:] - f[0]) / h

    # ------------------------------------------------------------ constraints
    def _pointwise(self, nodes: np.ndarray, rows: dict | None = None, grad: bool = False):
        """Each spatial constraint at the output curve's interior samples (or at ``rows``, by
        constraint): (name, rows, g, ∇_p g or None)."""
        lim, sc, ell = self.lim, self.scene, self.ell
        b = 1e-4 * lim.L0
        out = []
        pts_all = self.B @ nodes
        names = ["terrain"] + (["ceiling"] if math.isfinite(lim.ceiling) else [])
        for name in names:
            r = np.arange(len(pts_all)) if rows is None else rows.get(name)
            if r is None:
                continue
            pts = pts_all[r]
            h = sc.terrain.clearance(pts)
            g = (h - lim.d_min - b) if name == "terrain" else (lim.ceiling - h - b)
            gh = None
            if grad:
                gh = np.column_stack([-sc.terrain.gradient(pts), np.ones(len(pts))]) / ell
                gh = gh if name == "terrain" else -gh
            out.append((name, r, g / ell, gh))
        top = lim.ceiling_amsl  # above sea level: the altitude itself
        r = np.arange(len(pts_all)) if rows is None else rows.get("service_ceiling")
        if math.isfinite(top) and r is not None:
            g = top - pts_all[r, 2] - b
            gz = np.tile([0.0, 0.0, -1.0 / ell], (len(r), 1)) if grad else None
            out.append(("service_ceiling", r, g / ell, gz))
        eps = 1e-4 * ell
        kinds = obstacle_distances(sc, pts_all[:1])
        for kind in kinds:
            r = np.arange(len(pts_all)) if rows is None else rows.get(kind)
            if r is None:
                continue
            pts = pts_all[r]
            d = obstacle_distances(sc, pts)[kind]
            gd = None
            if grad:
                gd = np.empty((len(pts), 3))
                for k in range(3):
                    step = np.zeros(3)
                    step[k] = eps
                    hi = obstacle_distances(sc, pts + step)[kind]
                    lo = obstacle_distances(sc, pts - step)[kind]
                    gd[:, k] = (hi - lo) / (2 * eps * ell)
            out.append((kind, r, (d - lim.margin_m - b) / ell, gd))
        return out

    def select(self, q: np.ndarray) -> dict:
        """The constraints within the band of being active at q: which rows, and for the turn
        the pairs of parameters one segment apart."""
        nodes = self.nodes(q)
        rp, lim = self.rp, self.lim
        sel = {"points": {}}
        for name, _, g, _ in self._pointwise(nodes):
            rows = np.flatnonzero(g < rp.band)
            if rows.size:
                sel["points"][name] = rows
        d = self.D @ nodes
        dh = np.hypot(d[:, 0], d[:, 1])
        pitch = np.degrees(np.arctan2(np.abs(d[:, 2]), dh))
        sel["pitch"] = np.flatnonzero(pitch > lim.max_pitch_deg - rp.band_deg)
        # the turn: each parameter against the one a segment Δ of horizontal arc ahead
        pts = SplineBasis.build(len(nodes), self.model.degree, len(self.D)).B @ nodes
        sigma = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])
        ahead = np.searchsorted(sigma, sigma + lim.spacing_m)
        ok = ahead < len(sigma)
        i, k = np.flatnonzero(ok), ahead[ok]
        cos = np.sum(d[i, :2] * d[k, :2], axis=1) / np.maximum(dh[i] * dh[k], 1e-300)
        near = np.degrees(np.arccos(np.clip(cos, -1, 1))) > lim.max_turn_deg - rp.band_deg
        sel["turn"] = (i[near], k[near])
        seg = np.linalg.norm(np.diff(self.G @ nodes, axis=0), axis=1)
        sel["segment"] = np.flatnonzero(seg < lim.min_segment_m * (1 + rp.band))
        sel["scale"] = float(np.median(np.linalg.norm(d, axis=1))) or 1.0
        return sel

    def constraints(self, sel: dict):
        """The SLSQP inequality constraints (fun, jac) of a selection."""
        lim, rp = self.lim, self.rp
        tan_p = math.tan(math.radians(max(lim.max_pitch_deg - rp.inside_deg, 0.1)))
        cos_t = math.cos(math.radians(max(lim.max_turn_deg - rp.inside_deg, 0.1)))
        pi, (ti, tk) = sel["pitch"], sel["turn"]
        si, scale = sel["segment"], sel["scale"]
        names = sel["points"]

        def values(q, with_jac):
            nodes = self.nodes(q)
            gs, js = [], []
            if names:
                for _, rows, g, grad in self._pointwise(nodes, names, with_jac):
                    gs.append(g)
                    if with_jac:
                        js.append(self._jac(self.B[rows], grad))
            if pi.size:
                d = self.D[pi] @ nodes
                dh = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
                gs.append((tan_p * dh - np.abs(d[:, 2])) / scale)
                if with_jac:
                    grad = np.column_stack(
                        [tan_p * d[:, 0] / dh, tan_p * d[:, 1] / dh, -np.sign(d[:, 2])]
                    )
                    js.append(self._jac(self.D[pi], grad / scale))
            if ti.size:
                a, b = (self.D[ti] @ nodes)[:, :2], (self.D[tk] @ nodes)[:, :2]
                na = np.maximum(np.linalg.norm(a, axis=1), 1e-300)
                nb = np.maximum(np.linalg.norm(b, axis=1), 1e-300)
                cos = np.sum(a * b, axis=1) / (na * nb)
                gs.append(cos - cos_t)
                if with_jac:
                    ga = b / (na * nb)[:, None] - cos[:, None] * a / (na**2)[:, None]
                    gb = a / (na * nb)[:, None] - cos[:, None] * b / (nb**2)[:, None]
                    zero = np.zeros((len(ti), 1))
                    js.append(
                        self._jac(self.D[ti], np.hstack([ga, zero]))
                        + self._jac(self.D[tk], np.hstack([gb, zero]))
                    )
            if si.size:
                p = self.G @ nodes
                v = p[si + 1] - p[si]
                ln = np.maximum(np.linalg.norm(v, axis=1), 1e-300)
                gs.append((ln - lim.min_segment_m * (1 + 1e-3)) / lim.min_segment_m)
                if with_jac:
                    u = v / ln[:, None] / lim.min_segment_m
                    js.append(self._jac(self.G[si + 1], u) - self._jac(self.G[si], u))
            if not gs:
                return (np.ones(1), np.zeros((1, len(q)))) if with_jac else np.ones(1)
            return (np.concatenate(gs), np.vstack(js)) if with_jac else np.concatenate(gs)

        return {
            "type": "ineq",
            "fun": lambda q: values(q, False),
            "jac": lambda q: values(q, True)[1],
        }

    def measure(self, q: np.ndarray | None, curve_basis: SplineBasis, nodes=None) -> Measure:
        """The plan's measure of the path of q (or of ``nodes`` themselves)."""
        nodes = self.nodes(q) if nodes is None else np.asarray(nodes, dtype=float)
        cm = curve_manoeuvres(nodes, self.model.degree, self.lim.spacing_m)
        return measure(self.scene, curve_basis.curve(nodes), cm, self.lim)


def _better(a: tuple[Measure, float], b: tuple[Measure, float]) -> bool:
    """Deb's rules on (measure, cost): a strictly better than b."""
    if a[0].total != b[0].total:
        return a[0].total < b[0].total
    return a[1] < b[1]


def repair(
    scene,
    enc: Encoding,
    model: CostModel,
    nodes: np.ndarray,
    lim: Limits,
    params: RepairParams | None = None,
    curve_samples: int = 1000,
) -> RepairResult:
    """Repair the path ``nodes`` (n+2, 3) on ``enc``'s planes so that its flown curve
    (``curve_samples`` points) keeps ``lim``, minimising ``model``'s cost (module docstring)."""
    rp = params or RepairParams()
    if not isinstance(rp, RepairParams):
        raise InputError(f"repair takes RepairParams, not {type(rp).__name__}")
    pr = _Problem(scene, enc, model, lim, rp, curve_samples)
    basis = SplineBasis.build(enc.n_nodes + 2, model.degree, curve_samples)
    q0 = pr.variables(nodes)
    start = (pr.measure(None, basis, nodes), float(model(np.asarray(nodes, float)[None])[0]))
    best, best_q = start, q0
    nit = rounds = 0
    stopped = ""
    reason = impossible(scene, enc, lim)
    q = q0
    while not reason and not best[0].ok and rounds < rp.rounds:
        rounds += 1
        cons = pr.constraints(pr.select(q))
        seen: list[np.ndarray] = []
        short = [float(np.maximum(-cons["fun"](q), 0.0).sum())]  # the round's violation

        def watch(xk, seen=seen, cons=cons, q_start=q, short=short):
            seen.append(np.array(xk))
            g = cons["fun"](xk)
            if not rp.polish and g.min() >= 0 and pr.cost(xk) <= pr.cost(q_start):
                raise _Inside
            short.append(float(np.maximum(-g, 0.0).sum()))
            if stalled(short[-2], short[-1]):
                raise _Stalled

        try:
            res = minimize(
                pr.cost,
                q,
                jac=pr.gradient,
                method="SLSQP",
                bounds=list(zip(pr.lo, pr.hi, strict=True)),
                constraints=[cons],
                callback=watch,
                options={"maxiter": rp.max_iterations, "ftol": 1e-9},
            )
            nit += int(res.nit)
            q = np.clip(res.x, pr.lo, pr.hi)
        except _Inside:
            nit += len(seen)
            q = np.clip(seen[-1], pr.lo, pr.hi)
        except _Stalled:
            nit += len(seen)
            q = np.clip(seen[-1], pr.lo, pr.hi)
            stopped = (
                f"gave up: SLSQP iteration {len(seen)} of round {rounds} changed the violation of "
                f"the round's constraints ({short[-1]:.6g}) by less than {STALL_REL:g} of it, "
                "no progress"
            )
        except _Stop:
            nit += len(seen)
            q = seen[-1] if seen else q
            stopped = (
                f"stopped at its budget ({rp.max_evaluations} evaluated paths or "
                f"{rp.max_time_s:g} s)"
            )
        try:
            now = (pr.measure(q, basis), pr.cost(q))
        except _Stop:
            now = (pr.measure(q, basis), float(model(pr.nodes(q)[None])[0]))
        if _better(now, best):
            best, best_q = now, q
        if stopped:
            break
    after = best[0]
    t = time.perf_counter() - pr.t0
    if start[0].ok:
        msg = "within every limit already: nothing to repair"
    elif after.ok:
        msg = (
            f"repaired in {rounds} round(s), {nit} SLSQP iterations, {pr.nfev} evaluated paths "
            f"and {t:.2f} s: violation {start[0].total:.3g} → 0"
        )
    else:
        why = f"no path can keep the limits: {reason}" if reason else (stopped or
              f"not within {rounds} round(s) of at most {rp.max_iterations} SLSQP iterations")  # fmt: skip
        msg = (
            f"cannot repair ({why}); violation {start[0].total:.3g} → {after.total:.3g}, "
            f"still: {after.describe()}"
        )
    out = np.array(nodes, dtype=float) if best_q is q0 else pr.nodes(best_q)
    return RepairResult(out, start[0], after, pr.nfev, nit, rounds, t, msg)
