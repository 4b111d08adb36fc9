"""Clamped B-spline smoothing of node paths (paper §2.4).

C(u) = Σ_i d_i N_{i,k}(u), u ∈ [0, 1], with the node path as control polygon d_0 … d_m and the
Cox–de Boor basis N_{i,k} on the clamped knot vector
    t = (0, …, 0, 1/(m−k+1), 2/(m−k+1), …, 1, …, 1)   (k+1 zeros and k+1 ones),
so that C(0) = d_0 = S and C(1) = d_m = E. It is not an interpolating spline: the curve cuts the
polygon's corners, which is why clearance and collision are checked again on the curve.

The knots are fixed for a given number of nodes, so the basis matrices for the sample parameters
(and their derivatives) are built once; a whole population is smoothed by one matrix product.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline

from .workspace import FRESH, Workspace


def clamped_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Clamped uniform knot vector on [0, 1] for ``n_ctrl`` control points."""
    if n_ctrl < degree + 1:
        raise ValueError(
            f"a degree-{degree} B-spline needs at least {degree + 1} control points, got {n_ctrl}"
        )
    inner = np.linspace(0.0, 1.0, n_ctrl - degree + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


@dataclass(frozen=True, eq=False)
class SplineBasis:
    """Basis matrices of a clamped B-spline at fixed sample parameters.

    Attributes:
        n_ctrl: number of control points (nodes, S and E included).
        degree: spline degree (3 = cubic).
        u: (S,) sample parameters in [0, 1].
        B: (S, n_ctrl) basis matrix: curve = B @ ctrl.
        dB: derivatives of the basis with respect to u, (order, S, n_ctrl), orders 1..3.
    """

    n_ctrl: int
    degree: int
    u: np.ndarray
    B: np.ndarray = field(repr=False)
    dB: np.ndarray = field(repr=False)

    @classmethod
    def build(cls, n_ctrl: int, degree: int = 3, samples: int = 400) -> SplineBasis:
        degree = min(degree, n_ctrl - 1)
        knots = clamped_knots(n_ctrl, degree)
        u = np.linspace(0.0, 1.0, samples)
        eye = np.eye(n_ctrl)
        spl = BSpline(knots, eye, degree, extrapolate=False)
        B = spl(u)
        # BSpline evaluates the right end with the right-continuous convention; pin C(1) = d_m.
        B[-1] = 0.0
        B[-1, -1] = 1.0
        d = []
        for order in (1, 2, 3):
            if order <= degree:
                dv = spl.derivative(order)(u)
                dv[-1] = spl.derivative(order)(1.0 - 1e-12)
                d.append(np.nan_to_num(dv))
            else:
                d.append(np.zeros_like(B))
        for a in (u, B):
            a.setflags(write=False)
        dB = np.stack(d)
        dB.setflags(write=False)
        return cls(n_ctrl, degree, u, B, dB)

    @staticmethod
    def greville(n_ctrl: int, degree: int = 3) -> np.ndarray:
        """Greville abscissae ξ_i = (t_{i+1} + … + t_{i+k}) / k: where control point i acts most."""
        degree = min(degree, n_ctrl - 1)
        t = clamped_knots(n_ctrl, degree)
        return np.array([t[i + 1 : i + degree + 1].mean() for i in range(n_ctrl)])

    @classmethod
    def at(cls, n_ctrl: int, degree: int, u: np.ndarray) -> np.ndarray:
        """Basis matrix (len(u), n_ctrl) at given parameters."""
        degree = min(degree, n_ctrl - 1)
        spl = BSpline(clamped_knots(n_ctrl, degree), np.eye(n_ctrl), degree, extrapolate=False)
        B = np.nan_to_num(spl(np.clip(u, 0.0, 1.0 - 1e-12)))
        B[np.asarray(u) >= 1.0] = np.eye(n_ctrl)[-1]
        return B

    def curve(self, ctrl: np.ndarray) -> np.ndarray:
        """Smoothed curves: ctrl (..., n_ctrl, 3) → (..., S, 3)."""
        return self.B @ ctrl  # one broadcast matrix product: several times faster than einsum

    def derivative(self, ctrl: np.ndarray, order: int) -> np.ndarray:
        """d^order C / du^order at the samples: (..., S, 3)."""
        return self.dB[order - 1] @ ctrl


def arc_length(points: np.ndarray) -> np.ndarray:
    """Length of polylines (..., S, 3) → (...)."""
    return np.linalg.norm(np.diff(points, axis=-2), axis=-1).sum(axis=-1)


def curve_kinematics(
    basis: SplineBasis, ctrl: np.ndarray, speed_mps: float = 1.0
) -> dict[str, np.ndarray]:
    """Velocity, acceleration and jerk along a curve flown at constant speed.

    With s the arc length and C' = dC/du: the unit tangent is T = C'/|C'|, the curvature
    κ = |C' × C''| / |C'|³, and at constant speed v the acceleration is v²κ normal to the path;
    the jerk is v³ d(κN)/ds, evaluated by finite differences along s.

    Returns a dict of (S, 3) arrays ``position, velocity, acceleration, jerk`` and (S,) arrays
    ``s`` (arc length, m) and ``curvature`` (1/m).
    """
    ctrl = np.asarray(ctrl, dtype=float)
    p = basis.curve(ctrl)
    d1 = basis.derivative(ctrl, 1)
    d2 = basis.derivative(ctrl, 2)
    speed_u = np.linalg.norm(d1, axis=-1)
    speed_u = np.maximum(speed_u, 1e-12)
    tangent = d1 / speed_u[..., None]
    cross = np.cross(d1, d2)
    curvature = np.linalg.norm(cross, axis=-1) / speed_u**3
    # dT/ds = κN = (C'' − (C''·T)T) / |C'|²
    kn = (d2 - np.sum(d2 * tangent, axis=-1, keepdims=True) * tangent) / speed_u[..., None] ** 2
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=-1))])
    acc = speed_mps**2 * kn
    jerk = (
        np.gradient(acc, s, axis=0, edge_order=1) * speed_mps if len(s) > 2 else np.zeros_like(acc)
    )
    return {
        "position": p,
        "velocity": speed_mps * tangent,
        "acceleration": acc,
        "jerk": jerk,
        "s": s,
        "curvature": curvature,
    }


def sample_weights(
    seg: np.ndarray, seg_h: np.ndarray, ws: Workspace = FRESH
) -> tuple[np.ndarray, np.ndarray]:
    """From chord lengths (pop, S−1), 3-D and horizontal: each sample's spacing (the longer
    of its two chords, horizontally: the terrain rises with horizontal distance) and its share
    w_j of the arc length (half of each chord; 0 at the fixed end points), (pop, S) each."""
    shape = (*seg.shape[:-1], seg.shape[-1] + 1)
    spacing = ws.get("spacing", shape)
    np.maximum(seg_h[..., :-1], seg_h[..., 1:], out=spacing[..., 1:-1])
    spacing[..., 0], spacing[..., -1] = seg_h[..., 0], seg_h[..., -1]
    w = ws.get("w", shape)
    w[..., 0] = w[..., -1] = 0.0
    np.add(seg[..., :-1], seg[..., 1:], out=w[..., 1:-1])
    return spacing, np.multiply(w, 0.5, out=w)
