"""Filling a DEM's nodata holes smoothly: the harmonic surface (Laplace's equation) across each
hole, its edges the DEM's own cells.

GDAL's inverse-distance fill (``rasterio.fill.fillnodata``) leaves a seam where the values
taken from opposite edges of a hole meet: on a smooth slope a hole a few cells wide gets a step
of metres within one cell, which reads as a steep face (a pad beside it refused for the slope,
a planned climb that is not there). The harmonic fill is the smoothest surface that meets the
hole's edges: no seam, a plane reproduced exactly inside the grid, and its values within those
of the cells around the hole (the maximum principle), so it adds no peak or pit the DEM does not
hold. Solved on the hole's cells alone: a 5-point Laplacian, at the grid's border no neighbour
beyond (zero slope across the border: a hole on the border is level across it, not a plane), by
a sparse direct solve, for up to ``DIRECT_MAX`` hole cells. Beyond that, or should the result
not be finite and within the known cells' range, GDAL's fill with its 3 × 3 smoothing passes
stands (the caller's).
"""

from __future__ import annotations

import warnings

import numpy as np

DIRECT_MAX = 250_000  # hole cells solved directly (sparse LU); beyond, GDAL's smoothed fill


def harmonic_fill(heights: np.ndarray, missing: np.ndarray) -> np.ndarray | None:
    """``heights`` (ny, nx) with its ``missing`` cells replaced by the harmonic surface across
    them; None for more than ``DIRECT_MAX`` of them, or for a result that is not finite within
    the known cells' range (the caller's fill stands)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    h = np.array(heights, dtype=np.float64)
    miss = np.asarray(missing, dtype=bool)
    n = int(miss.sum())
    if n == 0:
        return h
    if n > DIRECT_MAX or n == miss.size:
        return None
    ny, nx = h.shape
    index = np.full(h.shape, -1, dtype=np.int64)
    index[miss] = np.arange(n)
    r, c = np.nonzero(miss)
    rows, cols, vals = [np.arange(n)], [np.arange(n)], []
    rhs = np.zeros(n)
    diag = np.zeros(n)
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        rr, cc = r + dr, c + dc
        k = np.flatnonzero((rr >= 0) & (rr < ny) & (cc >= 0) & (cc < nx))
        diag[k] += 1.0
        nb = index[rr[k], cc[k]]
        unknown = nb >= 0
        rows.append(k[unknown])
        cols.append(nb[unknown])
        vals.append(np.full(int(unknown.sum()), -1.0))
        known = k[~unknown]
        np.add.at(rhs, known, h[rr[known], cc[known]])
    vals.insert(0, diag)
    a = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsc()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a singular system is caught below, not printed
        x = spsolve(a, rhs)
    known = h[~miss]
    lo, hi = float(known.min()), float(known.max())
    span = 1e-6 * max(1.0, hi - lo)
    if not (np.all(np.isfinite(x)) and x.min() >= lo - span and x.max() <= hi + span):
        return None
    h[miss] = x
    return h
