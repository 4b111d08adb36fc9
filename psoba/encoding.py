"""Encoding of paths on perpendicular planes (paper §2.1, ``docs/model.md``).

S and E are the mission's take-off and landing points (the start and goal, raised to the minimum
clearance where they are lower). The horizontal projection of the segment from S to E is divided into n+1 equal parts;
through each of the n division points stands a vertical plane perpendicular to it. Node k lies on
plane k: its along-track position is fixed, its lateral offset y'_k and its altitude z_k are the
decision variables. A point of the unit cube [0, 1]^(2n) decodes to the path [S, P_1 … P_n, E]:

    P_k = S_h + a_k·û + y'_k·v̂ + z_k·ẑ,   a_k = k·|SE_h|/(n+1),
    y'_k = lo_k + x_{2k}·(hi_k − lo_k),    z_k = z_lo + x_{2k+1}·(z_hi − z_lo),

with û the unit horizontal vector from S to E, v̂ = ẑ × û (to the left), [lo_k, hi_k] the lateral
offsets on plane k that stay over the terrain, and [z_lo, z_hi] the scene's altitude box: from
the lowest terrain to the highest terrain plus the ceiling (or plus the start–goal distance when
the scene has no ceiling). z_k is absolute altitude (the paper divides space into horizontal layers).
The lateral range is a corridor of ±``corridor``·|SE_h| about SE (default ±0.5·|SE_h|: for the
paper's box the whole box), clipped to the terrain.

Initial populations (:func:`random_paths`) are random smooth paths from S to E, random walks over
a few anchor planes, kept in the corridor and above the terrain, whose smoothed curves honour the
vehicle's pitch and turn limits. Random points of the cube itself are zigzags 8–13 times longer
than SE, from which no optimiser of the paper's budget (100 × 50) recovers a smooth path; every
algorithm is given the same initial population for the same seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, is_whole
from .scene import Scene


@dataclass(frozen=True, eq=False)
class Encoding:
    """Decode unit-cube points to waypoint paths for one scene.

    Attributes:
        n_nodes: n, the number of free nodes (the path has n + 2 points).
        corridor: half-width of the lateral search range as a fraction of |SE_h| (the planes'
            length: the paper's Figure 1 draws them finite), clipped to the terrain.
        dim: 2n, the search-space dimension.
    """

    scene: Scene
    n_nodes: int = 50
    corridor: float = 0.5
    start: np.ndarray = field(init=False, repr=False)
    goal: np.ndarray = field(init=False, repr=False)
    base: np.ndarray = field(init=False, repr=False)  # (n, 2) points on SE_h
    lateral: np.ndarray = field(init=False, repr=False)  # (2,) unit v̂
    lat_lo: np.ndarray = field(init=False, repr=False)
    lat_hi: np.ndarray = field(init=False, repr=False)
    z_lo: float = field(init=False)
    z_hi: float = field(init=False)

    def __post_init__(self) -> None:
        n = self.n_nodes
        if not is_whole(n) or n < 2:
            raise InputError(
                f"number of nodes n = {n!r} must be a whole number ≥ 2; give n ≥ 2 (the paper uses 50)"
            )
        # the planned path runs from the take-off point to the landing point (scene.Mission)
        s = np.asarray(self.scene.mission.takeoff_m, dtype=float)
        g = np.asarray(self.scene.mission.landing_m, dtype=float)
        d = g[:2] - s[:2]
        L = float(np.hypot(*d))
        if L < 1e-6:
            raise InputError(
                "start and goal are at the same horizontal position; move the goal away from the start"
            )
        u = d / L
        v = np.array([-u[1], u[0]])
        a = np.arange(1, n + 1) * L / (n + 1)
        base = s[:2] + a[:, None] * u
        xmin, ymin, xmax, ymax = self.scene.terrain.bounds
        lo = np.full(n, -np.inf)
        hi = np.full(n, np.inf)
        # Clip the line base + t·v to the terrain rectangle, slab by slab.
        for axis, (bmin, bmax) in enumerate(((xmin, xmax), (ymin, ymax))):
            if abs(v[axis]) < 1e-12:
                continue
            t1 = (bmin - base[:, axis]) / v[axis]
            t2 = (bmax - base[:, axis]) / v[axis]
            lo = np.maximum(lo, np.minimum(t1, t2))
            hi = np.minimum(hi, np.maximum(t1, t2))
        if not (
            isinstance(self.corridor, int | float)
            and math.isfinite(self.corridor)
            and self.corridor > 0
        ):
            raise InputError(
                f"corridor = {self.corridor!r} must be a positive fraction of the start–goal distance"
            )
        half = self.corridor * L
        lo = np.minimum(np.maximum(lo, -half), 0.0)
        hi = np.maximum(np.minimum(hi, half), 0.0)
        tmin, tmax = self.scene.terrain.elevation_range_m
        ceiling = self.scene.airspace.ceiling_agl_m
        top = tmax + (ceiling if math.isfinite(ceiling) else max(L, 10.0))
        top = min(top, self.scene.airspace.ceiling_amsl_m)  # no node above the service ceiling
        z_lo = min(tmin, s[2], g[2])
        z_hi = max(top, s[2], g[2])
        for name, val in (
            ("start", s),
            ("goal", g),
            ("base", base),
            ("lateral", v),
            ("lat_lo", lo),
            ("lat_hi", hi),
        ):
            if isinstance(val, np.ndarray):
                val = val.copy()
                val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "z_lo", float(z_lo))
        object.__setattr__(self, "z_hi", float(z_hi))

    @property
    def dim(self) -> int:
        return 2 * self.n_nodes

    @property
    def plane_spacing_m(self) -> float:
        return float(np.hypot(*(self.goal[:2] - self.start[:2]))) / (self.n_nodes + 1)

    def decode(self, x: np.ndarray) -> np.ndarray:
        """Unit-cube points (pop, 2n) → waypoint paths (pop, n+2, 3); a (2n,) point → (n+2, 3)."""
        x = np.asarray(x, dtype=float)
        single = x.ndim == 1
        x = np.atleast_2d(x)
        if x.shape[-1] != self.dim:
            raise InputError(
                f"a path of {self.n_nodes} nodes has {self.dim} coordinates, got {x.shape[-1]}"
            )
        x = np.clip(x, 0.0, 1.0)
        off = self.lat_lo + x[:, 0::2] * (self.lat_hi - self.lat_lo)  # (pop, n)
        paths = np.empty((x.shape[0], self.n_nodes + 2, 3))
        paths[:, 0], paths[:, -1] = self.start, self.goal
        inner = paths[:, 1:-1]
        xy = np.multiply(off[..., None], self.lateral, out=inner[..., :2])  # (pop, n, 2)
        np.add(self.base[None], xy, out=xy)
        np.multiply(x[:, 1::2], self.z_hi - self.z_lo, out=inner[..., 2])
        np.add(self.z_lo, inner[..., 2], out=inner[..., 2])
        return paths[0] if single else paths

    def encode(self, paths: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`decode` for paths whose nodes lie on the planes."""
        p = np.atleast_3d(np.asarray(paths, dtype=float))
        inner = p[:, 1:-1]
        off = np.einsum("pnc,c->pn", inner[..., :2] - self.base, self.lateral)
        width = np.where(self.lat_hi > self.lat_lo, self.lat_hi - self.lat_lo, 1.0)
        x = np.empty((p.shape[0], self.dim))
        x[:, 0::2] = (off - self.lat_lo) / width
        x[:, 1::2] = (inner[..., 2] - self.z_lo) / (self.z_hi - self.z_lo)
        return np.clip(x, 0.0, 1.0)

    def straight(self) -> np.ndarray:
        """The straight start→goal path on the planes (lateral offset 0, altitude interpolated)."""
        n = self.n_nodes
        t = np.arange(1, n + 1) / (n + 1)
        inner = np.column_stack([self.base, self.start[2] + t * (self.goal[2] - self.start[2])])
        return np.vstack([self.start, inner, self.goal])


def _lipschitz_band(lo: np.ndarray, hi: np.ndarray, dist: np.ndarray, slope: float):
    """The tightest band [LO, HI] ⊂ [lo, hi] of functions with |f_k − f_j| ≤ slope·dist_kj:
    LO_k = max_j(lo_j − slope·dist_kj), HI_k = min_j(hi_j + slope·dist_kj); (..., N) each."""
    reach = slope * dist
    return (lo[..., None, :] - reach).max(axis=-1), (hi[..., None, :] + reach).min(axis=-1)


def random_paths(
    enc: Encoding,
    rng: np.random.Generator,
    pop: int,
    anchors: int = 4,
    max_pitch_deg: float = 30.0,
    max_turn_deg: float = 60.0,
    tries: int = 20,
) -> np.ndarray:
    """Random smooth paths as unit-cube points (pop, 2n) whose curves honour the vehicle's limits.

    Let β = min(φ_max/2, 45°) and tan θ' = tan θ_max · cos β. Then:

    - Lateral: a random walk over ``anchors`` anchor planes from 0 at S to 0 at E, each step
      uniform within ±tan β times the distance between the anchors along the track and kept in
      the band of offsets from which the corridor (and the return to 0 at E) stays reachable;
      linear between the anchors. Every segment's horizontal direction is within β of SE_h.
    - Altitude: a random walk over the same anchors, joined by monotone cubic interpolation
      (PCHIP), is clipped to the band [LO, HI] of altitudes that can stay between
      min(d_min, h_max) and h_max above the terrain at every node, and at S and E, at a polygon
      pitch of θ' or less (``_lipschitz_band``); then it is raised to its least θ'-limited
      majorant z_k = max_j(c_j − tan θ'·|s_k − s_j|) (s the horizontal arc length), which stays in
      the band and meets S and E.

    With every polygon segment within β of one direction and of pitch θ' or less, the smoothed
    curve turns by at most 2β ≤ φ_max and climbs or descends at θ_max or less (docs/model.md,
    "The initial population", proves it). A path whose route admits no such altitudes (the
    terrain along it rises faster than θ' allows from S or to E) is drawn again, up to ``tries``
    times; one that still has none is clipped to the altitude band, and breaks the pitch limit.
    On the built-in scenes every path of every population tried honours both limits
    (tests/test_encoding.py).
    """
    from scipy.interpolate import PchipInterpolator

    n = enc.n_nodes
    sc = enc.scene
    air = sc.airspace
    beta = min(math.radians(max_turn_deg) / 2, math.pi / 4)
    tan_b = math.tan(beta)
    tan_p = math.tan(math.radians(max_pitch_deg)) * math.cos(beta)
    # anchor planes (by index 1..n) with S (0) and E (n+1) at the ends
    idx = np.unique(np.round(np.linspace(1, n, max(1, min(anchors, n)) + 2)[1:-1]).astype(int))
    pos = np.concatenate([[0], idx, [n + 1]]).astype(float)
    along = np.abs(pos[:, None] - pos[None]) * enc.plane_spacing_m
    lo_a = np.concatenate([[0.0], enc.lat_lo[idx - 1], [0.0]])
    hi_a = np.concatenate([[0.0], enc.lat_hi[idx - 1], [0.0]])
    lat_lo, lat_hi = _lipschitz_band(lo_a, hi_a, along, tan_b)
    nodes = np.arange(1, n + 1, dtype=float)
    # linear interpolation between the anchors, as one matrix for every row
    interp = np.stack([np.interp(nodes, pos, e) for e in np.eye(len(pos))], axis=1)
    ceiling = (  # above the ground; under a service ceiling below the highest terrain, the
        # drawn heights are capped at it below (``np.minimum(…, enc.z_hi)``) instead
        air.ceiling_agl_m
        if math.isfinite(air.ceiling_agl_m)
        else max(enc.z_hi - sc.terrain.elevation_range_m[1], air.min_clearance_m + 1.0)
    )
    lo_agl = min(air.min_clearance_m, ceiling)
    s_z, e_z = enc.start[2], enc.goal[2]

    def draw(m: int) -> tuple[np.ndarray, np.ndarray]:
        lat = np.zeros((m, len(pos)))
        for j in range(1, len(pos)):
            step = rng.uniform(-1, 1, m) * tan_b * along[j, j - 1]
            lat[:, j] = np.clip(lat[:, j - 1] + step, lat_lo[j], lat_hi[j])
        xy = enc.base[None] + (lat @ interp.T)[..., None] * enc.lateral  # (m, n, 2)
        ground = sc.terrain.height(xy)
        full_xy = np.concatenate(
            [
                np.broadcast_to(enc.start[:2], (m, 1, 2)),
                xy,
                np.broadcast_to(enc.goal[:2], (m, 1, 2)),
            ],
            axis=1,
        )
        s = np.zeros((m, n + 2))
        np.cumsum(np.linalg.norm(np.diff(full_xy, axis=1), axis=-1), axis=1, out=s[:, 1:])
        dist = np.abs(s[:, :, None] - s[:, None, :])
        ends = np.ones((m, 1))
        lo = np.concatenate([s_z * ends, ground + lo_agl, e_z * ends], axis=1)
        hi = np.concatenate(
            [s_z * ends, np.minimum(ground + ceiling, enc.z_hi), e_z * ends], axis=1
        )
        LO, HI = _lipschitz_band(lo, hi, dist, tan_p)
        ok = np.all(LO <= HI + 1e-9, axis=1)
        # altitude walk over the anchors, then PCHIP at every node
        a = np.concatenate([[0], idx, [n + 1]])
        z = np.empty((m, len(pos)))
        z[:, 0], z[:, -1] = s_z, e_z
        for j in range(1, len(pos) - 1):
            step = rng.uniform(-1, 1, m) * tan_p * along[j, j - 1]
            z[:, j] = np.clip(z[:, j - 1] + step, LO[:, a[j]], HI[:, a[j]])
        raw = PchipInterpolator(pos, z, axis=1)(np.arange(n + 2, dtype=float))
        cand = np.clip(raw, LO, HI)
        zz = (cand[:, None, :] - tan_p * dist).max(axis=-1)  # the least θ'-limited majorant
        zz[~ok] = np.clip(raw[~ok], lo[~ok], hi[~ok])  # no such altitudes: the band, steeper
        return np.concatenate([full_xy, zz[..., None]], axis=-1), ok

    paths, ok = draw(pop)
    for _ in range(tries):
        if ok.all():
            break
        redo = np.flatnonzero(~ok)
        paths[redo], ok[redo] = draw(len(redo))
    return enc.encode(paths)
