"""The planning cost J = w1·J_fuel + w2·J_alt + w3·J_col + w4·J_man (docs/model.md).

Every term is dimensionless, so one set of weights serves the paper's 100 m box and a real DEM's
kilometres alike. With L0 = |SE| the straight start–goal distance and ℓ = L0/100 a length scale,
on samples p_j (j = 0..S−1, p_0 = S and p_{S−1} = E) of the evaluated geometry (the smoothed
curve, or the node polyline sampled densely along every segment) with clearance
h_j = z_j − H(x_j, y_j):

Fuel (paper Eq. 2: range plus climb energy)
    J_fuel = Σ_i (c_l·l_i + c_h·max(0, z_{i+1} − z_i)) / L0        (c_l = 1, c_h = 1; 1 for a level straight line)

Altitude threat (paper Eq. 3)
    J_alt = mean_j h_j/h_max                                          (prefer low flight)
          + M·P(d_req,j − h_j) + M·P(h_j − h_max)
    where P(δ) = Σ_j w_j·max(δ_j, 0) / (L0·ℓ) is the violation's depth integrated along the path
    (w_j = ½(|p_j − p_{j−1}| + |p_{j+1} − p_j|), 0 at the fixed end points S and E), and
    d_req,j = d_min + ½·Δs_j·|∇H(p_j)| keeps the path clear between samples too (Δs_j the longer
    horizontal length of sample j's two chords: ½·Δs_j·|∇H| is what the terrain can rise, to
    first order, before the next sample looks), and h_max is the ceiling above ground.

Collision threat (paper Eq. 4)
    J_col = Σ_k T_k · mean_j ρ_k / max(d_jk, ρ_k)                    (ρ_k = max(R_k, ℓ): T_k/d, scaled)
          + M·(P(in a building) + P(in a no-fly zone) + P(within a threat radius R_k))

Manoeuvrability (paper Eqs. 5–7, psoba/manoeuvre.py), on the flown curve sampled at ``per_span``
points per knot span (or on the nodes, when the cost is evaluated on the node polyline)
    J_man = λ·[Σ_j c·max(0, φ_j − φ_max)/φ_max + Σ_j c·max(0, θ_j − θ_max)/θ_max
               + Σ_i max(0, l_min − l_i)/l_min]
    θ_j the pitch of chord j (and of the curve's tangents at S and E), φ_j its turn to the chord
    one knot span ahead (about one segment of the polygon), l_i the distance between consecutive
    nodes' points of the curve, c = 1/per_span on the curve (a knot span of the curve weighs as
    one segment of the polygon) and 1 on the nodes.

M = 1000 and λ = 1. Penalties are graded, local and finite (proportional to how deep and over how
long), never inf or NaN, so an optimiser can climb out of infeasibility. A path is ``feasible``
when no sample is below d_min or above the ceiling, inside a building, a no-fly zone or a threat
radius; manoeuvre limits are reported apart (``manoeuvre_ok``), as soft constraints.
Hard constraints: :meth:`CostModel.evaluate` (the total violation from the same evaluation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import geometry as geo
from .bspline import SplineBasis, sample_weights
from .constraints import Obstacles
from .errors import InputError, is_whole, require_numbers
from .manoeuvre import (  # the angles of Eqs. 5–7 live there; re-exported for callers of cost
    chord_excess,
    pitch_angles,
    plane_spacing_m,
    segment_lengths,
    turn_angles,
)
from .scene import Scene
from .workspace import FRESH, PerThread, Workspace

__all__ = [
    "TERMS",
    "CostModel",
    "CostParams",
    "CostWeights",
    "Violation",
    "cost_terms",
    "pitch_angles",
    "segment_lengths",
    "turn_angles",
]

TERMS = ("fuel", "altitude", "collision", "manoeuvre")
_TOL = 1e-6


@dataclass(frozen=True)
class CostWeights:
    """w1..w4 of the cost. The paper gives 0.2, 0.2, 0.3; w4 = 0.3 is ours (they sum to 1)."""

    fuel: float = 0.2
    altitude: float = 0.2
    collision: float = 0.3
    manoeuvre: float = 0.3

    def __post_init__(self) -> None:
        require_numbers(self, TERMS, label="weight")
        if sum(getattr(self, name) for name in TERMS) <= 0:
            raise InputError("the cost weights are all zero; give at least one weight > 0")

    def as_array(self) -> np.ndarray:
        return np.array([self.fuel, self.altitude, self.collision, self.manoeuvre])


@dataclass(frozen=True)
class CostParams:
    """Constants of the cost and the vehicle's manoeuvre limits.

    Attributes:
        max_turn_deg: φ_max, the largest turn between consecutive segments (Eq. 5).
        max_pitch_deg: θ_max, the steepest climb or descent of a segment (Eq. 6).
        min_segment_m: l_min, the minimum inertia distance (Eq. 7).
        climb_factor: c_h, the energy of one metre of climb in metres of range.
        penalty: M, the constant of the hard-constraint penalties.
        manoeuvre_penalty: λ.
    """

    max_turn_deg: float = 60.0
    max_pitch_deg: float = 30.0
    min_segment_m: float = 1.0
    climb_factor: float = 1.0
    penalty: float = 1000.0
    manoeuvre_penalty: float = 1.0

    def __post_init__(self) -> None:
        positive = (
            "max_turn_deg",
            "max_pitch_deg",
            "min_segment_m",
            "penalty",
            "manoeuvre_penalty",
        )
        require_numbers(self, positive, positive=True)
        require_numbers(self, ("climb_factor",))
        if not (0 < self.max_turn_deg <= 180 and 0 < self.max_pitch_deg < 90):
            raise InputError("max_turn_deg must be in (0, 180] and max_pitch_deg in (0, 90)")


@dataclass(frozen=True)
class Violation:
    """Where a path breaks a hard constraint: the worst sample of one kind."""

    constraint: str
    fraction: float  # of the samples
    worst_m: float  # deepest violation, metres
    where_m: tuple[float, float, float]

    def __str__(self) -> str:
        x, y, z = self.where_m
        share = "under 0.1" if 0 < self.fraction < 5e-4 else f"{100 * self.fraction:.1f}"
        return (
            f"{self.constraint}: {share} % of the path, worst {self.worst_m:.2f} m "
            f"at ({x:.1f}, {y:.1f}, {z:.1f})"
        )


@dataclass(frozen=True, eq=False)
class CostModel:
    """The cost of node paths in one scene, vectorised over a population.

    Args:
        scene: the scene.
        n_nodes: number of free nodes n (paths have n + 2 points).
        weights, params: see :class:`CostWeights`, :class:`CostParams`.
        smooth: evaluate the spatial terms on the smoothed B-spline (default; what is flown) or
            on the node polyline sampled densely along every segment.
        degree: B-spline degree.
        samples: number of samples of the evaluated geometry; by default enough for a spacing no
            wider than half the smallest obstacle, a terrain cell, and 1 % of |SE|.
        per_span: samples of the smoothed curve per knot span on which pitch and turn are
            measured (Eqs. 5–6).
        obstacle_margin_m: the obstacles grown by this margin in every depth (psoba.constraints).
    """

    scene: Scene
    n_nodes: int = 50
    weights: CostWeights = field(default_factory=CostWeights)
    params: CostParams = field(default_factory=CostParams)
    smooth: bool = True
    degree: int = 3
    samples: int | None = None
    per_span: int = 16
    obstacle_margin_m: float = 0.0
    basis: SplineBasis = field(init=False, repr=False)
    _t: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.weights, CostWeights) or not isinstance(self.params, CostParams):
            raise InputError("weights and params must be CostWeights and CostParams")
        if not (is_whole(self.per_span) and self.per_span >= 1):
            raise InputError(f"per_span = {self.per_span!r} must be a whole number ≥ 1")
        if not (is_whole(self.degree) and 1 <= self.degree <= 5):
            raise InputError(f"B-spline degree {self.degree!r} must be a whole number from 1 to 5")
        require_numbers(self, ("obstacle_margin_m",), label="cost")
        m = self.obstacle_margin_m
        object.__setattr__(self, "_obstacles", Obstacles(self.scene, m) if m else self.scene)
        mission = self.scene.mission
        L0 = float(np.linalg.norm(np.subtract(mission.landing_m, mission.takeoff_m)))
        object.__setattr__(self, "L0", L0)
        object.__setattr__(self, "ell", L0 / 100.0)
        n_samples = self.default_samples(self.scene) if self.samples is None else self.samples
        object.__setattr__(self, "samples", n_samples)
        n_ctrl = self.n_nodes + 2
        object.__setattr__(self, "basis", SplineBasis.build(n_ctrl, self.degree, n_samples))
        per_seg = max(2, math.ceil(n_samples / (n_ctrl - 1)))
        object.__setattr__(self, "_t", np.linspace(0.0, 1.0, per_seg, endpoint=False))
        Bn = SplineBasis.at(n_ctrl, self.degree, SplineBasis.greville(n_ctrl, self.degree))
        Bn.setflags(write=False)
        object.__setattr__(self, "_B_nodes", Bn)
        spans = n_ctrl - min(self.degree, n_ctrl - 1)
        man = SplineBasis.build(n_ctrl, self.degree, self.per_span * spans + 1)
        object.__setattr__(self, "_B_man", man.B)
        object.__setattr__(self, "segment_m", plane_spacing_m(self.scene, self.n_nodes))
        # one linear map from the nodes to every vector Eqs. 5–7 look at: the chords of the
        # sampled curve (or the segments), the end tangents' directions, Eq. 7's segments
        eye = np.eye(n_ctrl)
        if self.smooth:
            ops = [np.diff(man.B, axis=0), eye[[1, -1]] - eye[[0, -2]], np.diff(Bn, axis=0)]
        else:
            ops = [np.diff(eye, axis=0), np.zeros((0, n_ctrl)), np.diff(eye, axis=0)]
        op = np.ascontiguousarray(np.vstack(ops).T)
        op.setflags(write=False)
        object.__setattr__(self, "_man_op", op)
        object.__setattr__(self, "_man_split", (len(ops[0]), len(ops[0]) + len(ops[1])))
        ceiling = self.scene.airspace.ceiling_agl_m
        tmin, tmax = self.scene.terrain.elevation_range_m
        h_ref = ceiling if math.isfinite(ceiling) else max(tmax - tmin, L0)
        object.__setattr__(self, "h_ref", float(h_ref))
        object.__setattr__(self, "_work", PerThread())  # the evaluations' work arrays

    @staticmethod
    def default_samples(scene: Scene) -> int:
        """The curve's samples when none are given: half the narrowest obstacle, a DEM cell or
        |SE|/100 apart (the closest), over twice |SE| (planned paths run up to about that, the
        paper's box), 100 to 2000 of them."""
        m, t = scene.mission, scene.terrain
        L0 = float(np.linalg.norm(np.subtract(m.landing_m, m.takeoff_m)))
        sizes = [w for _, w in scene.obstacle_widths()]
        spacing = min([0.5 * min(sizes)] if sizes else [np.inf])
        spacing = min(spacing, min(t.dx_m, t.dy_m), L0 / 100.0)
        return int(np.clip(math.ceil(2.0 * L0 / spacing), 100, 2000))

    # ------------------------------------------------------------ geometry
    def geometry(self, paths: np.ndarray, ws: Workspace = FRESH) -> np.ndarray:
        """The samples the spatial terms are evaluated on: (pop, n+2, 3) → (pop, S, 3)."""
        if self.smooth:
            shape = (*paths.shape[:-2], self.basis.B.shape[0], 3)
            pts = np.matmul(self.basis.B, paths, out=ws.get("pts", shape))
            # each coordinate contiguous: every term reads the coordinates one at a time
            planes = ws.get("pts_planes", (3, *shape[:-1]))
            np.copyto(planes, np.moveaxis(pts, -1, 0))
            return np.moveaxis(planes, 0, -1)
        a = paths[..., :-1, None, :]
        b = paths[..., 1:, None, :]
        t = self._t[:, None]
        dense = (a + (b - a) * t).reshape(*paths.shape[:-2], -1, 3)
        return np.concatenate([dense, paths[..., -1:, :]], axis=-2)

    def manoeuvre_points(self, paths: np.ndarray) -> np.ndarray:
        """The (pop, n+2, 3) points Eq. 7 is measured between: the curve at the nodes' Greville
        abscissae, or the nodes themselves on the node polyline."""
        return self._B_nodes @ paths if self.smooth else paths

    def manoeuvre_samples(self, paths: np.ndarray) -> np.ndarray:
        """The polyline pitch and turn (Eqs. 5–6) are measured on: the smoothed curve at
        ``per_span`` points per knot span (pop, K, 3), or the nodes on the node polyline."""
        return self._B_man @ paths if self.smooth else paths

    HARD = ("low", "high", "building", "no_fly", "threat")

    def spatial(
        self, pts: np.ndarray, spacing_m: np.ndarray | None = None, ws: Workspace = FRESH
    ) -> dict[str, np.ndarray]:
        """Per-sample depths (pop, S) of every hard constraint, and the clearance.

        ``spacing_m`` (pop, S): each sample's spacing, the longer of its two chords horizontally;
        when given, each sample must clear the terrain by d_min plus ½·spacing·|∇H| there (what
        the terrain can rise, to first order, before the next sample). The five depths are views
        into one (5, pop, S) array, ``depth``. ``ws``: where the arrays are kept (fresh ones by
        default)."""
        sc, obs = self.scene, self._obstacles
        shape = pts.shape[:-1]
        dist = geo.threat_distances(sc.threats, pts, ws)
        depth = ws.get("depth", (5, *shape))
        req = sc.airspace.min_clearance_m
        if spacing_m is not None:  # the slope where ½·spacing·slope + d_min can exceed h
            t = np.multiply(spacing_m, 0.5, out=ws.get("req", shape))
            ground, h, slope = sc.terrain.clearance_and_slope(pts, t, req, ws)
            np.multiply(t, slope, out=t)
            req = np.add(t, req, out=t)
        else:
            ground = sc.terrain.height(pts)
            h = np.subtract(pts[..., 2], ground, out=ws.get("clearance", shape))
        np.maximum(np.subtract(req, h, out=depth[0]), 0.0, out=depth[0])
        np.maximum(np.subtract(h, sc.airspace.ceiling_agl_m, out=depth[1]), 0.0, out=depth[1])
        if math.isfinite(top := sc.airspace.ceiling_amsl_m):  # the depth above either ceiling
            above = np.subtract(pts[..., 2], top, out=ws.get("amsl", shape))
            np.maximum(depth[1], above, out=depth[1])
        grown = getattr(obs, "grown", obs)  # psoba.constraints.Obstacles, or the scene
        geo.buildings_depth(grown.buildings, pts, out=depth[2], ws=ws)
        geo.no_fly_depth(grown.no_fly, pts, out=depth[3], ws=ws)
        for k, prisms in ((2, sc.building_prisms), (3, sc.no_fly_prisms)):
            if len(prisms) and grown is obs:
                np.maximum(depth[k], prisms.depth(pts), out=depth[k])
            elif len(prisms):  # within the margin of the prisms
                obs.prism_depth(prisms, pts, depth[k])
        radii = grown.threat_radii  # grown by the margin, if any
        geo.threats_depth(radii, dist, shape, out=depth[4], tmp=ws.get("thr_t", shape))
        out = {"depth": depth, "clearance": h, "threat_distance": dist}
        out.update(zip(self.HARD, depth, strict=True))
        return out

    sample_weights = staticmethod(sample_weights)  # psoba.bspline

    def penalties(
        self, pts: np.ndarray, ws: Workspace = FRESH, feasible: bool = True
    ) -> dict[str, np.ndarray]:
        """P of every hard constraint on samples (pop, S, 3): the depth integrated along the path,
        Σ_j w_j·δ_j / (L0·ℓ), as a (5, pop) array under ``P``, with ``feasible`` (pop,; unless
        not asked for) and the spatial quantities of :meth:`spatial`."""
        cs = (*pts.shape[:-2], pts.shape[-2] - 1)
        p = np.moveaxis(pts, -1, 0)  # (3, pop, S): contiguous planes from :meth:`geometry`
        d = np.subtract(p[..., 1:], p[..., :-1], out=ws.get("d", (3, *cs)))
        h2 = np.multiply(d[0], d[0], out=ws.get("h2", cs))
        t = np.multiply(d[1], d[1], out=ws.get("t", cs))
        np.add(h2, t, out=h2)
        np.multiply(d[2], d[2], out=t)
        seg = np.sqrt(np.add(h2, t, out=t), out=ws.get("seg", cs))
        spacing, w = self.sample_weights(seg, np.sqrt(h2, out=h2), ws)
        sp = self.spatial(pts, spacing, ws)
        depth = sp["depth"]
        sp["P"] = np.einsum("kps,ps->kp", depth, w) / (self.L0 * self.ell)
        sp["weights"] = w
        if feasible:  # the constraints themselves on every sample, the end points included
            low = ws.get("low", pts.shape[:-1], np.bool_)
            np.less(sp["clearance"], self.scene.airspace.min_clearance_m - _TOL, out=low)
            sp["feasible"] = ~low.any(axis=-1) & np.all(depth[1:].max(axis=-1) <= _TOL, axis=0)
        sp["chords"], sp["dz"] = seg, d[2]
        return sp

    def manoeuvre(self, paths: np.ndarray) -> np.ndarray:
        """J_man (pop,) of node paths (pop, n+2, 3): Eqs. 5–7 (see the module docstring)."""
        return self.params.manoeuvre_penalty * self.manoeuvre_excess(paths)

    def manoeuvre_excess(self, paths: np.ndarray, ws: Workspace = FRESH) -> np.ndarray:
        """J_man / λ (pop,), the excess over Eqs. 5–7 (``manoeuvre.chord_excess``). On the curve
        the pitch is read on every chord and on the tangents at S and E (which no chord reaches),
        the turn of chord j against chord j + per_span, one knot span (about one segment Δ; the
        plan and the checks measure over Δ of arc exactly), for every fourth chord j."""
        pr = self.params
        pop, n_ctrl = paths.shape[0], paths.shape[1]
        c, r = (1.0 / self.per_span, self.per_span) if self.smooth else (1.0, 1)
        # one matrix product for the whole population: (3, pop, vectors), rows contiguous
        a3 = ws.get("man_in", (3, pop, n_ctrl))
        np.copyto(a3, paths.transpose(2, 0, 1))
        op = self._man_op
        v = np.matmul(a3.reshape(3 * pop, n_ctrl), op, out=ws.get("man_v", (3 * pop, op.shape[1])))
        k_end, k_seg = self._man_split
        return chord_excess(v.reshape(3, pop, -1), k_end, k_seg, pr, r, c, ws)

    # ------------------------------------------------------------ the terms
    def terms(
        self, paths: np.ndarray, violation: bool = False, feasible: bool = True
    ) -> dict[str, np.ndarray]:
        """Each named term (pop,) for node paths (pop, n+2, 3), plus ``total``, ``feasible`` and
        ``manoeuvre_ok`` (unless ``feasible`` is False: the cost alone needs neither); with
        ``violation``, also the total violation (:meth:`evaluate`) under ``violation``."""
        paths = np.asarray(paths, dtype=np.float64)
        single = paths.ndim == 2
        paths = np.atleast_3d(paths) if not single else paths[None]
        pr, ws = self.params, self._work.get()  # work arrays: none of them is returned
        M = pr.penalty
        sp = self.penalties(self.geometry(paths, ws), ws, feasible)
        climb = np.maximum(sp["dz"], 0.0, out=ws.get("climb", sp["dz"].shape)).sum(-1)
        fuel = (sp["chords"].sum(-1) + pr.climb_factor * climb) / self.L0
        P, c = sp["P"], sp["clearance"]
        above = np.maximum(c, 0.0, out=ws.get("above", c.shape)).mean(axis=-1)
        altitude = above / self.h_ref + M * (P[0] + P[1])
        collision = M * (P[2] + P[3] + P[4])
        if len(sc_f := self.scene.threat_factors):
            rho = np.maximum(self.scene.threat_radii, self.ell)
            dist = sp["threat_distance"]  # K arrays (pop, S)
            q = ws.get("above", c.shape)
            for k in range(len(sc_f)):  # per threat: a contiguous mean instead of a strided one
                np.divide(rho[k], np.maximum(dist[k], rho[k], out=q), out=q)
                collision = collision + sc_f[k] * np.mean(q, axis=-1)
        excess = self.manoeuvre_excess(paths, ws)
        man = pr.manoeuvre_penalty * excess
        out = {"fuel": fuel, "altitude": altitude, "collision": collision, "manoeuvre": man}
        w = self.weights
        out["total"] = (
            w.fuel * fuel + w.altitude * altitude + w.collision * collision + w.manoeuvre * man
        )
        if feasible:
            out["feasible"], out["manoeuvre_ok"] = sp["feasible"], man <= 0.0
        if violation:  # the depths over the tolerance, the terrain's against d_min itself
            depth = sp["depth"]
            low = np.subtract(self.scene.airspace.min_clearance_m, c, out=ws.get("above", c.shape))
            np.maximum(low, 0.0, out=low)
            counted = ws.get("counted", depth.shape)  # the depths over _TOL, else 0
            mask = ws.get("mask", depth.shape, np.bool_)
            np.greater(depth[1:], _TOL, out=mask[1:])
            np.greater(low, _TOL, out=mask[0])
            counted[...] = 0.0
            np.copyto(counted[1:], depth[1:], where=mask[1:])
            np.copyto(counted[0], low, where=mask[0])
            spatial = np.einsum("kps,ps->p", counted, sp["weights"]) / (self.L0 * self.ell)
            out["violation"] = excess + spatial
        if single:
            out = {k: v[0] for k, v in out.items()}
        return out

    def __call__(self, paths: np.ndarray) -> np.ndarray:
        """The total cost (pop,) of node paths (pop, n+2, 3)."""
        return self.terms(paths, feasible=False)["total"]

    def evaluate(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cost, total violation), each (pop,), of node paths (pop, n+2, 3) in one evaluation:
        the penalties' measures without M and λ, Σ_k P(δ_k) (depths over 10⁻⁶ m, the terrain's
        below d_min itself; obstacles grown by ``obstacle_margin_m``) + J_man/λ."""
        t = self.terms(paths, violation=True, feasible=False)
        return t["total"], t["violation"]

    # ------------------------------------------------------------ reporting
    def violations(self, path: np.ndarray) -> list[Violation]:
        """Every hard constraint one node path (n+2, 3) breaks, with its worst place."""
        return self.violations_on(self.geometry(np.asarray(path, dtype=float)[None])[0])

    def violations_on(self, pts: np.ndarray) -> list[Violation]:
        """Every hard constraint the points (K, 3) of a path break, with the worst place."""
        pts = np.asarray(pts, dtype=float)
        sp = self.spatial(pts[None])
        names = {
            "low": "below the minimum clearance (terrain)",
            "high": "above the ceiling",
            "building": "inside a building",
            "no_fly": "inside a no-fly zone",
            "threat": "inside a threat radius",
        }
        out = []
        for key, label in names.items():
            depth = sp[key][0]
            if np.any(bad := depth > _TOL):
                j = int(np.argmax(depth))
                where = tuple(float(v) for v in pts[j])
                out.append(Violation(label, float(np.mean(bad)), float(depth[j]), where))
        return out


def cost_terms(
    paths: np.ndarray, scene: Scene, weights: CostWeights | None = None, **kwargs
) -> dict[str, np.ndarray]:
    """Each named term and the weighted total for node paths (pop, n+2, 3) in ``scene``."""
    paths = np.asarray(paths)
    model = CostModel(
        scene, n_nodes=paths.shape[-2] - 2, weights=weights or CostWeights(), **kwargs
    )
    return model.terms(paths)
