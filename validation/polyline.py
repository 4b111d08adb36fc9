"""The least value of a distance along a polyline, not only at its vertices.

A check that measures a signed distance (to a building, a no-fly zone, a threat) at the samples
of a path alone can miss what lies between two of them: a wall thinner than the samples' spacing,
or the corner of a box the path cuts between samples. Each of these distances is 1-Lipschitz
(it changes by no more than the distance moved), so on a straight piece of length L whose ends
are at distances d₁ and d₂ it cannot fall below (d₁ + d₂ − L) / 2 (beside a cone's slanted side
the no-fly distance changes a little faster, which the bound takes). :func:`polyline_minimum`
halves every piece whose bound is below the least value found so far, until no piece's bound is,
to a tolerance: the least value along the whole polyline, where it is, and the share of the way
between the samples there (for a time). A path that runs along a wall at a near-constant distance
keeps its pieces open longest (the bound is loose there); ``MAX_POINTS`` caps the evaluations,
and ``PolylineMinimum.gap`` says how far below the value found the true least may still lie
(0 when the tolerance was reached).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

TOLERANCE_M = 0.01  # the least value is found to this
MAX_ROUNDS = 40  # halvings: a piece 2⁻⁴⁰ of its length is far below the tolerance
MAX_POINTS = 200_000  # evaluations between the samples at most (a path along a long wall)


@dataclass(frozen=True)
class PolylineMinimum:
    """The least value along a polyline: ``value``, at ``point`` (3,), on the piece from
    sample ``index`` to ``index + 1`` at the share ``frac`` of the way (0 at a sample); ``gap``:
    how far below ``value`` the least may lie when the search stopped at ``MAX_POINTS`` (else 0,
    within the tolerance)."""

    value: float
    point: np.ndarray
    index: int
    frac: float
    gap: float = 0.0


def polyline_minimum(
    fn: Callable[[np.ndarray], np.ndarray],
    pts: np.ndarray,
    values: np.ndarray | None = None,
    lipschitz: float = 1.0,
    tol: float = TOLERANCE_M,
) -> PolylineMinimum:
    """The least of ``fn`` ((K, 3) → (K,)) along the polyline ``pts`` (N, 3), N ≥ 1, to ``tol``;
    ``fn`` changes by at most ``lipschitz`` a metre moved (1 for a distance; the bound of a piece
    is then (d₁ + d₂ − lipschitz·L) / 2). ``values``: ``fn`` at the samples, if already computed.
    Pieces with a NaN end are left as they are (their samples' values stand)."""
    pts = np.asarray(pts, dtype=float)
    d = fn(pts) if values is None else np.asarray(values, dtype=float)
    k = int(np.nanargmin(d)) if np.isfinite(d).any() else 0
    best = PolylineMinimum(float(d[k]), pts[k].copy(), k, 0.0)
    if len(pts) < 2 or not np.isfinite(best.value):
        return best
    # the pieces still open: their ends, the ends' values, the sample each starts from and the
    # share of the way at each end
    a, b, da, db = pts[:-1], pts[1:], d[:-1], d[1:]
    index = np.arange(len(pts) - 1)
    fa, fb = np.zeros(len(a)), np.ones(len(a))
    spent = 0
    for _ in range(MAX_ROUNDS):
        bound = 0.5 * (da + db - lipschitz * np.linalg.norm(b - a, axis=1))
        open_ = bound < best.value - tol
        if not open_.any():
            break
        if spent + open_.sum() > MAX_POINTS:
            gap = best.value - float(np.nanmin(bound[open_]))
            return PolylineMinimum(best.value, best.point, best.index, best.frac, gap)
        spent += int(open_.sum())
        a, b, da, db = a[open_], b[open_], da[open_], db[open_]
        index, fa, fb = index[open_], fa[open_], fb[open_]
        m, fm = 0.5 * (a + b), 0.5 * (fa + fb)
        dm = fn(m)
        j = int(np.nanargmin(dm)) if np.isfinite(dm).any() else -1
        if j >= 0 and dm[j] < best.value:
            best = PolylineMinimum(float(dm[j]), m[j].copy(), int(index[j]), float(fm[j]))
        # each open piece becomes its two halves
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
        da, db = np.concatenate([da, dm]), np.concatenate([dm, db])
        index = np.concatenate([index, index])
        fa, fb = np.concatenate([fa, fm]), np.concatenate([fm, fb])
    return best
