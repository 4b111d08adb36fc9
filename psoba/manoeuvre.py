"""The vehicle's manoeuvre limits (paper Eqs. 5–7) measured on the curve that is flown.

On a polyline q_0 … q_K (the nodes, or the flown curve sampled densely), with chords
a_j = q_{j+1} − q_j, a_j^h their horizontal projections and σ_j the horizontal arc length at q_j:

    pitch (Eq. 6)   θ_j = atan(|Δz_j| / |a_j^h|)                   the climb or descent of chord j
    turn  (Eq. 5)   φ_j = ∠(a_j^h, a_k^h), k the chord that holds σ* = max(σ_j + Δ, σ_{j+1})
    length (Eq. 7)  l_i = |C(ξ_{i+1}) − C(ξ_i)|                    between consecutive nodes' points

The turn is the change of the horizontal direction over a stretch Δ of the path (at least to the
next chord), Δ the spacing of the encoding's planes, |SE_h|/(n+1): the length of one segment of
the paper's node polygon, so that the turn "between consecutive segments" of Eq. 5 reads the same
on a polygon (whose segments are at least Δ long: φ_j is the angle at node j+1) and on a dense
curve (the angle between its directions a segment's length apart). The minimum segment length of
Eq. 7 keeps its meaning, the distance between consecutive nodes, measured between the points of
the flown curve that belong to the nodes (their Greville abscissae ξ_i, ``SplineBasis.greville``).

On the flown curve C(u) the pitch is the tangent's, atan(|z'| / |(x', y')|): :func:`curve_manoeuvres`
samples the curve densely, finds the steepest tangents by bounded maximisation between samples
and lays, at each, a chord along the tangent itself (10⁻⁷ of the curve's length: the polyline
leaves the curve by a negligible 10⁻¹⁴ of it), so that the steepest chord of the polyline it
returns is the steepest tangent of the curve. The checks judge that polyline with the same three
functions. docs/model.md explains the choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import minimize_scalar

from .bspline import SplineBasis, clamped_knots
from .workspace import FRESH

_TANGENT_CHORD = 1e-7  # the chord laid along each steepest tangent, as a share of the length


def turn_angles(paths: np.ndarray) -> np.ndarray:
    """Turn angle φ (radians) at each interior node of the horizontal projection: (..., N) → (..., N−2)."""
    a = np.diff(np.asarray(paths)[..., :2], axis=-2)
    return _angle(a[..., :-1, :], a[..., 1:, :])


def pitch_angles(paths: np.ndarray) -> np.ndarray:
    """Pitch θ (radians) of each segment: atan(|Δz| / horizontal length): (..., N) → (..., N−1)."""
    d = np.diff(np.asarray(paths), axis=-2)
    return np.arctan2(np.abs(d[..., 2]), np.hypot(d[..., 0], d[..., 1]))


def segment_lengths(paths: np.ndarray) -> np.ndarray:
    """3-D length of each segment: (..., N) → (..., N−1)."""
    return np.linalg.norm(np.diff(np.asarray(paths), axis=-2), axis=-1)


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return np.arctan2(np.abs(cross), np.sum(a * b, axis=-1))


def windowed_turns(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """φ_j (radians) of every chord of polylines (..., K, 3) → (..., K−1); see the module docstring.

    A chord whose stretch σ* reaches the end of the path has no turn ahead of it (0).
    """
    p = np.asarray(points, dtype=float)
    shape = p.shape[:-2]
    p = p.reshape(-1, *p.shape[-2:])
    a = np.diff(p[..., :2], axis=-2)  # (R, K−1, 2)
    rows, n_ch = a.shape[:2]
    sigma = np.zeros((rows, n_ch + 1))
    np.cumsum(np.hypot(a[..., 0], a[..., 1]), axis=-1, out=sigma[:, 1:])
    end = sigma[:, -1:]
    target = np.maximum(sigma[:, :-1] + spacing_m, sigma[:, 1:])
    valid = target < end
    # one sorted search for all rows: row r's arc lengths shifted by r·(longest + Δ + 1)
    shift = (np.arange(rows) * (float(end.max()) + spacing_m + 1.0))[:, None]
    flat = (sigma[:, :-1] + shift).ravel()
    k = np.searchsorted(flat, (np.minimum(target, end) + shift).ravel(), side="right") - 1
    k = np.clip(k.reshape(rows, n_ch) - np.arange(rows)[:, None] * n_ch, 0, n_ch - 1)
    ahead = np.take_along_axis(a, k[..., None], axis=-2)
    phi = np.where(valid, _angle(a, ahead), 0.0)
    return phi.reshape(*shape, n_ch)


def chord_excess(
    v: np.ndarray, k_end: int, k_seg: int, pr, r: int, c: float, ws=FRESH
) -> np.ndarray:
    """J_man / λ (pop,) from the vectors (3, pop, K) of :class:`psoba.cost.CostModel`'s
    manoeuvre operator: the chords (``[:k_end]``), the end tangents (``[k_end:k_seg]``) and
    Eq. 7's segments (``[k_seg:]``); ``pr`` the CostParams, ``r`` the chords a turn looks
    ahead, ``c`` the weight of a chord; ``ws`` where the work arrays are kept. The pitch is read
    on every chord and tangent, the turn of chord j against chord j + r for every r/4-th chord
    (weighing r/4); angles only where a limit is exceeded (elsewhere tangents and cosines
    decide).
    """
    pop = v.shape[1]
    phi_max = math.radians(pr.max_turn_deg)
    theta_max = math.radians(pr.max_pitch_deg)
    dx, dy, dz = v[0, :, :k_end], v[1, :, :k_end], v[2, :, :k_end]  # the chords (pop, K−1)
    h2 = np.multiply(dx, dx, out=ws.get("man_h2", dx.shape))
    t = np.multiply(dy, dy, out=ws.get("man_t", dx.shape))
    h2 = np.add(h2, t, out=h2)
    excess = np.zeros(pop)
    tan2 = math.tan(theta_max) ** 2
    for z, hh in ((dz, h2), (v[2, :, k_end:k_seg], np.sum(v[:2, :, k_end:k_seg] ** 2, axis=0))):
        zz = np.multiply(z, z, out=ws.get("man_zz", z.shape))  # the chords, the end tangents
        steep = np.greater(
            zz,
            np.multiply(hh, tan2, out=t[:, : z.shape[1]]),
            out=ws.get("man_b", z.shape, np.bool_),
        )
        idx = np.flatnonzero(steep)  # one pass over the mask; then only the steep chords
        if idx.size:
            rows, cols = np.divmod(idx, steep.shape[1])
            theta = np.arctan2(np.abs(z[rows, cols]), np.sqrt(hh[rows, cols]))
            excess += np.bincount(rows, (theta - theta_max) / theta_max, pop)
    if pr.max_turn_deg < 180 and dx.shape[1] > r:
        st = max(1, r // 4)  # a turn every quarter span: it changes slowly along the curve
        a = slice(0, -r, st)
        b = slice(r, None, st)
        dot = np.multiply(dx[:, a], dx[:, b], out=ws.get("man_dot", dx[:, a].shape))
        q = np.multiply(dy[:, a], dy[:, b], out=ws.get("man_q", dot.shape))
        np.add(dot, q, out=dot)
        np.sqrt(np.multiply(h2[:, a], h2[:, b], out=q), out=q)
        sharp = np.less(
            dot,
            np.multiply(q, math.cos(phi_max), out=q),
            out=ws.get("man_s", dot.shape, np.bool_),
        )
        idx = np.flatnonzero(sharp)
        if idx.size:  # the cross products of the sharp pairs only
            rows, cols = np.divmod(idx, sharp.shape[1])
            ca = cols * st  # the pair's chords: columns ca and ca + r
            cb = ca + r
            cross = dx[rows, ca] * dy[rows, cb] - dy[rows, ca] * dx[rows, cb]
            phi = np.arctan2(np.abs(cross), dot[rows, cols])
            excess += st * np.bincount(rows, (phi - phi_max) / phi_max, pop)
    seg = v[:, :, k_seg:]
    lengths = np.sqrt(np.sum(seg * seg, axis=0))
    short = np.maximum(pr.min_segment_m - lengths, 0.0).sum(-1) / pr.min_segment_m
    return c * excess + short


def plane_spacing_m(scene, n_nodes: int) -> float:
    """Δ = |SE_h| / (n + 1), the spacing of the encoding's planes: one segment of the node polygon."""
    s = np.asarray(scene.mission.takeoff_m, dtype=float)
    g = np.asarray(scene.mission.landing_m, dtype=float)
    return float(np.hypot(*(g[:2] - s[:2]))) / (n_nodes + 1)


def node_points(nodes: np.ndarray, degree: int) -> np.ndarray:
    """The flown curve at the nodes' Greville abscissae: (n+2, 3) → (n+2, 3)."""
    n = len(nodes)
    return SplineBasis.at(n, degree, SplineBasis.greville(n, degree)) @ np.asarray(nodes, float)


@dataclass(frozen=True)
class CurveManoeuvres:
    """Eqs. 5–7 on one flown curve: the polyline they are measured on and the extremes.

    Attributes:
        polyline: (K, 3) the curve at ``per_span`` points per knot span, plus, at each steepest
            tangent, the curve's point and a chord along the tangent.
        node_points: (n+2, 3) the curve at the nodes' Greville abscissae (Eq. 7).
        max_pitch_deg: the steepest tangent of the curve.
        max_turn_deg: the largest turn φ_j of the polyline (``windowed_turns``).
        min_segment_m: the shortest distance between consecutive node points.
    """

    polyline: np.ndarray
    node_points: np.ndarray
    max_pitch_deg: float
    max_turn_deg: float
    min_segment_m: float

    def within(self, max_pitch_deg: float, max_turn_deg: float, min_segment_m: float) -> bool:
        """No limit exceeded (by more than the checks' tolerance of 10⁻⁶)."""
        return (
            self.max_pitch_deg <= max_pitch_deg + 1e-6
            and self.max_turn_deg <= max_turn_deg + 1e-6
            and self.min_segment_m >= min_segment_m - 1e-6
        )


def _tangent_pitch(d1: np.ndarray) -> np.ndarray:
    return np.arctan2(np.abs(d1[..., 2]), np.hypot(d1[..., 0], d1[..., 1]))


def curve_manoeuvres(
    nodes: np.ndarray, degree: int, spacing_m: float, per_span: int = 32
) -> CurveManoeuvres:
    """Eqs. 5–7 on the clamped B-spline of ``nodes`` (n+2, 3); see the module docstring."""
    nodes = np.asarray(nodes, dtype=float)
    n_ctrl = len(nodes)
    k = min(degree, n_ctrl - 1)
    spl = BSpline(clamped_knots(n_ctrl, k), nodes, k)
    d1 = spl.derivative(1)
    u = np.linspace(0.0, 1.0, per_span * (n_ctrl - k) + 1)
    theta = _tangent_pitch(d1(u))
    # the steepest tangents: refine every sampled local maximum within 1° of the largest
    left = np.concatenate([[-np.inf], theta[:-1]])
    right = np.concatenate([theta[1:], [-np.inf]])
    peaks = np.flatnonzero((theta >= left) & (theta >= right) & (theta >= theta.max() - 0.0175))
    peaks = peaks[np.argsort(theta[peaks])[::-1][:16]]
    grid = spl(u)
    grid[0], grid[-1] = nodes[0], nodes[-1]
    step = _TANGENT_CHORD * float(np.linalg.norm(np.diff(grid, axis=0), axis=1).sum())
    best, keys, pts = float(theta.max()), [u], [grid]
    for j in peaks:
        lo, hi = u[max(j - 1, 0)], u[min(j + 1, len(u) - 1)]
        r = minimize_scalar(
            lambda s: -float(_tangent_pitch(d1(s))),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        # the maximum, or the sample or bracket end where it lies (the search stops short of them)
        us = max((float(r.x), lo, u[j], hi), key=lambda s: float(_tangent_pitch(d1(s))))
        best = max(best, float(_tangent_pitch(d1(us))))
        t = d1(us)
        t = step * t / max(float(np.linalg.norm(t)), 1e-300)
        p = spl(us)
        # the curve's point and a chord along its tangent, forwards (backwards near E)
        keys.append([us, us + 1e-12] if us < 0.5 else [us - 1e-12, us])
        pts.append([p, p + t] if us < 0.5 else [p - t, p])
    keys, pts = np.concatenate(keys), np.concatenate(pts)
    refined = keys[len(u) :]
    near = np.abs(u[:, None] - refined[None]).min(axis=1, initial=np.inf) < 1e-4
    near[0] &= bool(np.any(refined == 0.0))  # S and E stay, unless a pair holds them
    near[-1] &= bool(np.any(refined == 1.0))
    keep = np.concatenate([~near, np.ones(len(refined), bool)])
    order = np.argsort(keys[keep], kind="stable")
    poly = pts[keep][order]
    chord_pitch = pitch_angles(poly)
    best = max(best, float(chord_pitch.max()))
    nps = node_points(nodes, degree)
    return CurveManoeuvres(
        polyline=poly,
        node_points=nps,
        max_pitch_deg=math.degrees(best),
        max_turn_deg=math.degrees(float(windowed_turns(poly, spacing_m).max(initial=0.0))),
        min_segment_m=float(segment_lengths(nps).min()),
    )
