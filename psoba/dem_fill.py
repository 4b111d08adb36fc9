"""Filling a DEM's nodata holes smoothly: the harmonic surface (Laplace's equation) across each
hole, its edges the DEM's own cells.

GDAL's inverse-distance fill (``rasterio.fill.fillnodata``) leaves a seam where the values
taken from opposite edges of a hole meet: on a smooth slope a hole a few cells wide gets a step
of metres within one cell, which reads as a steep face (a pad beside it refused for the slope,
a planned climb that is not there). The harmonic fill is the smoothest surface that meets the
hole's edges: it reproduces a plane exactly and has no seam; its extremes lie on the edges, so it
adds no peak or pit the DEM does not hold. Solved on the hole's cells alone (a 5-point Laplacian;
at the grid's border the surface extended linearly past it, at a corner a plane's rule), by a
sparse direct solve, for up to ``DIRECT_MAX`` hole cells (0.8 s for 90 000 on this project's
machine); beyond, GDAL's fill with its 3 × 3 smoothing passes stands.
"""

from __future__ import annotations

import numpy as np

DIRECT_MAX = 250_000  # hole cells solved directly (sparse LU); beyond, GDAL's smoothed fill


def harmonic_fill(heights: np.ndarray, missing: np.ndarray) -> np.ndarray | None:
    """``heights`` (ny, nx) with its ``missing`` cells replaced by the harmonic surface across
    them; None for more than ``DIRECT_MAX`` of them (the caller's fill stands)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    h = np.array(heights, dtype=np.float64)
    miss = np.asarray(missing, dtype=bool)
    n = int(miss.sum())
    if n == 0 or n > DIRECT_MAX:
        return h if n == 0 else None
    ny, nx = h.shape
    index = np.full(h.shape, -1, dtype=np.int64)
    index[miss] = np.arange(n)
    r, c = np.nonzero(miss)
    rows, cols, vals = [], [], []
    rhs = np.zeros(n)
    diag = np.zeros(n)
    inside = {}
    for d in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        rr, cc = r + d[0], c + d[1]
        inside[d] = (rr >= 0) & (rr < ny) & (cc >= 0) & (cc < nx)
    # along an axis with a neighbour on both sides, its second difference; at the grid's border
    # that axis is left out (the surface extended linearly past it, so a plane stays a plane);
    # where neither axis has both (a corner), a plane's rule from its three inward neighbours
    axes = {0: ((1, 0), (-1, 0)), 1: ((0, 1), (0, -1))}
    both = {a: inside[p] & inside[q] for a, (p, q) in axes.items()}
    corner = ~(both[0] | both[1])

    def term(k, rr, cc, w):  # w·x[rr, cc] in the rows k: a matrix entry or a known value
        nb = index[rr, cc]
        unknown = nb >= 0
        rows.append(k[unknown])
        cols.append(nb[unknown])
        vals.append(np.full(int(unknown.sum()), float(w)))
        known = ~unknown
        np.add.at(rhs, k[known], -w * h[rr[known], cc[known]])

    for d, ok in inside.items():
        k = np.flatnonzero(ok & both[0 if d[0] else 1])
        diag[k] += 1.0
        term(k, r[k] + d[0], c[k] + d[1], -1.0)
    # corners: x = x(+a) + x(+b) − x(+a+b), a and b inward along each axis (a plane's own rule)
    down = np.where(inside[(1, 0)], 1, -1)
    right = np.where(inside[(0, 1)], 1, -1)
    k = np.flatnonzero(corner)
    diag[k] += 1.0
    term(k, r[k] + down[k], c[k], -1.0)
    term(k, r[k], c[k] + right[k], -1.0)
    term(k, r[k] + down[k], c[k] + right[k], 1.0)
    rows.append(np.arange(n))
    cols.append(np.arange(n))
    vals.append(diag)
    a = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
    h[miss] = spsolve(a.tocsc(), rhs)
    return h
