"""Terrain: a height field on a regular grid in local ENU metres, with vectorised queries.

The grid holds heights at nodes ``x_i = x0 + i·dx``, ``y_j = y0 + j·dy`` (row ``j`` = south to
north, column ``i`` = west to east). Between nodes the height is bilinear, the same model the
planner's cost and the flight simulator's ground contact use, so both see one terrain.

Queries outside the grid are clamped to its edge (the terrain is continued flat outward); use
:meth:`Terrain.contains` to tell whether points are over the grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .workspace import FRESH, Workspace


@dataclass(frozen=True, eq=False)
class Terrain:
    """A height field.

    Attributes:
        heights_m: (ny, nx) float64 heights above sea level in metres, row 0 the southern edge.
            Read-only.
        dx_m, dy_m: node spacing east and north, metres.
        x0_m, y0_m: position of node (0, 0), metres (0 for synthetic terrain; a DEM terrain's
            nodes sit on its cell centres, from up to a cell west and south of the origin).
        source: where the heights came from (a file path, ``builtin:…`` or ``synthetic``).
        crs: the projected coordinate system the local frame is a shifted copy of (PROJ string
            or WKT), empty for synthetic terrain.
        offset_m: (east, north) of the local origin in ``crs`` coordinates.
        filled_cells: number of nodata nodes filled by interpolation when the DEM was loaded.
        filled_mask: (ny, nx) bool, true at those nodes (None when there are none).
    """

    heights_m: np.ndarray
    dx_m: float
    dy_m: float
    x0_m: float = 0.0
    y0_m: float = 0.0
    source: str = "synthetic"
    crs: str = ""
    offset_m: tuple[float, float] = (0.0, 0.0)
    filled_cells: int = 0
    filled_mask: np.ndarray | None = field(default=None, repr=False)
    # the DEM's own surface on the same nodes where ``heights_m`` is raised above it to be never
    # below its cells (a resampled or decimated DEM: psoba.dem); None where they are the same
    ground: Terrain | None = field(default=None, repr=False, compare=False)
    _grad: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _coef: np.ndarray = field(init=False, repr=False)
    _coef_planes: np.ndarray = field(init=False, repr=False)
    slope_bound: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        h = np.array(self.heights_m, dtype=np.float64)
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise InputError(
                f"terrain needs a grid of at least 2 × 2 heights, got shape {h.shape}; "
                "use a larger DEM window"
            )
        if not np.all(np.isfinite(h)):
            raise InputError(
                f"terrain has {int(np.sum(~np.isfinite(h)))} heights that are NaN or infinite; "
                "fill or crop the nodata cells"
            )
        for name in ("dx_m", "dy_m"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise InputError(
                    f"terrain spacing {name} = {v} must be a positive number of metres"
                )
        h.setflags(write=False)
        object.__setattr__(self, "heights_m", h)
        # Cell-wise partial derivatives of the bilinear surface are evaluated on demand; store
        # the node differences once so that slope queries are as cheap as height queries.
        ddx = np.diff(h, axis=1) / self.dx_m  # (ny, nx-1)
        ddy = np.diff(h, axis=0) / self.dy_m  # (ny-1, nx)
        ddx.setflags(write=False)
        ddy.setflags(write=False)
        object.__setattr__(self, "_grad", (ddx, ddy))
        # Per cell, the bilinear coefficients (h00, h10−h00, h01−h00, h11−h10−h01+h00) side by
        # side: one gather of a contiguous row per query point instead of four scattered ones.
        coef = np.stack(
            [
                h[:-1, :-1],
                h[:-1, 1:] - h[:-1, :-1],
                h[1:, :-1] - h[:-1, :-1],
                h[1:, 1:] - h[:-1, 1:] - h[1:, :-1] + h[:-1, :-1],
            ],
            axis=-1,
        ).reshape(-1, 4)
        coef.setflags(write=False)
        object.__setattr__(self, "_coef", coef)
        planes = np.ascontiguousarray(coef.T)  # (4, cells): each coefficient gathered apart
        planes.setflags(write=False)
        object.__setattr__(self, "_coef_planes", planes)
        # |∂H/∂x| ≤ (|c1| + |c3|)/dx and |∂H/∂y| ≤ (|c2| + |c3|)/dy in every cell: a bound of
        # the slope anywhere, 1 % above the largest (far above the rounding of what
        # height_and_slope computes)
        a = np.abs(coef)
        gx, gy = (a[:, 1] + a[:, 3]) / self.dx_m, (a[:, 2] + a[:, 3]) / self.dy_m
        object.__setattr__(self, "slope_bound", 1.01 * float(np.sqrt(gx * gx + gy * gy).max()))

    # ------------------------------------------------------------------ extent
    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx) nodes."""
        return self.heights_m.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the node hull, metres."""
        ny, nx = self.shape
        return (
            self.x0_m,
            self.y0_m,
            self.x0_m + (nx - 1) * self.dx_m,
            self.y0_m + (ny - 1) * self.dy_m,
        )

    @property
    def width_m(self) -> float:
        return self.bounds[2] - self.bounds[0]

    @property
    def depth_m(self) -> float:
        return self.bounds[3] - self.bounds[1]

    @property
    def elevation_range_m(self) -> tuple[float, float]:
        return float(self.heights_m.min()), float(self.heights_m.max())

    def contains(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """(N,) bool: whether each of the (N, ≥2) points lies over the grid (edges included)."""
        p = np.asarray(xy, dtype=np.float64)
        xmin, ymin, xmax, ymax = self.bounds
        tol = 1e-9 * max(1.0, xmax - xmin, ymax - ymin)
        return (
            (p[..., 0] >= xmin + margin_m - tol)
            & (p[..., 0] <= xmax - margin_m + tol)
            & (p[..., 1] >= ymin + margin_m - tol)
            & (p[..., 1] <= ymax - margin_m + tol)
        )

    # ----------------------------------------------------------------- queries
    def _cell(self, xy: np.ndarray):
        p = np.asarray(xy, dtype=np.float64)
        ny, nx = self.shape
        fx = np.clip((p[..., 0] - self.x0_m) / self.dx_m, 0.0, nx - 1.0)
        fy = np.clip((p[..., 1] - self.y0_m) / self.dy_m, 0.0, ny - 1.0)
        i = np.minimum(fx.astype(np.intp), nx - 2)
        j = np.minimum(fy.astype(np.intp), ny - 2)
        return i, j, fx - i, fy - j

    def ground_height(self, xy: np.ndarray) -> np.ndarray:
        """The DEM's own surface at ``xy`` (``ground``), where :meth:`height` is raised above it;
        :meth:`height` elsewhere."""
        return (self.ground or self).height(xy)

    def height(self, xy: np.ndarray) -> np.ndarray:
        """Terrain height (metres above sea level) under points of shape (..., ≥2): (...)."""
        i, j, tx, ty = self._cell(xy)
        c = self._coef[j * (self.shape[1] - 1) + i]
        # Bilinear: H = (1-tx)(1-ty)h00 + tx(1-ty)h10 + (1-tx)ty h01 + tx ty h11
        #             = h00 + tx(h10−h00) + ty(h01−h00) + tx·ty(h11−h10−h01+h00)
        return c[..., 0] + tx * (c[..., 1] + ty * c[..., 3]) + ty * c[..., 2]

    def height_and_slope(
        self, xy: np.ndarray, ws: Workspace = FRESH
    ) -> tuple[np.ndarray, np.ndarray]:
        """Height and |∇H| (metres per metre) at points (..., ≥2), from one lookup of the cell.

        With H = c0 + tx·c1 + ty·c2 + tx·ty·c3 in the cell: ∂H/∂x = (c1 + ty·c3)/dx and
        ∂H/∂y = (c2 + tx·c3)/dy, the same derivatives as :meth:`gradient`. ``ws``: where the
        work arrays and the two results are kept (psoba.workspace; fresh arrays by default).
        The slope is never above ``slope_bound``.
        """
        h, gx, gy = self.height_and_gradient(xy, ws)
        return h, np.hypot(gx, gy, out=ws.get("ter_slope", h.shape))

    def clearance_and_slope(
        self, xyz: np.ndarray, reach: np.ndarray, base: float, ws: Workspace = FRESH
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height, clearance h (the points' z less the height) and slope at points (..., 3),
        the slope only where a clearance of base + reach·slope could be above h (reach ≥ 0, of
        the points' shape), 0 elsewhere: there base + reach·(any slope) stays below h, so such
        a clearance is met with the slope or with 0 in its place (``slope_bound``). The
        clearance is a work array of ``ws`` named ``clearance``."""
        ground, gx, gy = self.height_and_gradient(xyz, ws)
        h = np.subtract(xyz[..., 2], ground, out=ws.get("clearance", ground.shape))
        # ter_ty is free again: height_and_gradient is done with it
        bound = np.multiply(reach, self.slope_bound, out=ws.get("ter_ty", h.shape))
        need = np.less(h, np.add(bound, base, out=bound), out=ws.get("ter_need", h.shape, bool))
        slope = ws.get("ter_slope", h.shape)
        slope[...] = 0.0
        return ground, h, np.hypot(gx, gy, out=slope, where=need)  # as height_and_slope

    def height_and_gradient(
        self, xy: np.ndarray, ws: Workspace = FRESH
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height, ∂H/∂x and ∂H/∂y at points (..., ≥2): :meth:`height_and_slope` before the
        slope's square root (|∇H| = hypot(∂H/∂x, ∂H/∂y)), all three work arrays of ``ws``."""
        p = np.asarray(xy, dtype=np.float64)
        shape = p.shape[:-1]
        ny, nx = self.shape
        tx, ty = ws.get("ter_tx", shape), ws.get("ter_ty", shape)
        i, j = ws.get("ter_i", shape, np.intp), ws.get("ter_j", shape, np.intp)
        for f, k, q, o, d, n in (
            (tx, i, 0, self.x0_m, self.dx_m, nx),
            (ty, j, 1, self.y0_m, self.dy_m, ny),
        ):
            # f = clip((p − o)/d, 0, n − 1), k = min(int(f), n − 2), f −= k: as _cell
            if o:
                np.subtract(p[..., q], o, out=f)
                np.divide(f, d, out=f)
            else:  # p − 0 is p, bit for bit
                np.divide(p[..., q], d, out=f)
            np.maximum(f, 0.0, out=f)
            np.minimum(f, n - 1.0, out=f)
            np.copyto(k, f, casting="unsafe")  # truncation, as astype
            np.minimum(k, n - 2, out=k)
            np.subtract(f, k, out=f)
        np.multiply(j, nx - 1, out=j)
        np.add(j, i, out=j)
        # each coefficient gathered into a contiguous array (the cells are in range: no checks)
        c0, c1, c2, c3 = c = ws.get("ter_c", (4, *shape))
        for k in range(4):
            np.take(self._coef_planes[k], j, out=c[k], mode="clip")
        a = np.multiply(ty, c3, out=ws.get("ter_a", shape))
        np.add(c1, a, out=a)  # ∂H/∂tx, shared by the height and the slope
        h = np.multiply(tx, a, out=ws.get("ter_h", shape))
        np.add(c0, h, out=h)
        np.multiply(ty, c2, out=ty)  # ty is not needed after this
        np.add(h, ty, out=h)
        np.multiply(tx, c3, out=tx)
        np.add(c2, tx, out=tx)
        np.divide(tx, self.dy_m, out=tx)
        np.divide(a, self.dx_m, out=a)
        return h, a, tx

    def clearance(self, xyz: np.ndarray) -> np.ndarray:
        """Height above the terrain (metres, negative underground) of points (..., 3): (...)."""
        p = np.asarray(xyz, dtype=np.float64)
        return p[..., 2] - self.height(p)

    def gradient(self, xy: np.ndarray) -> np.ndarray:
        """(∂H/∂x, ∂H/∂y) of the bilinear surface at points (..., ≥2): (..., 2), metres/metre."""
        i, j, tx, ty = self._cell(xy)
        ddx, ddy = self._grad
        gx = (1.0 - ty) * ddx[j, i] + ty * ddx[j + 1, i]
        gy = (1.0 - tx) * ddy[j, i] + tx * ddy[j, i + 1]
        return np.stack([gx, gy], axis=-1)

    def slope(self, xy: np.ndarray) -> np.ndarray:
        """Terrain slope angle in radians at points (..., ≥2): (...)."""
        g = self.gradient(xy)
        return np.arctan(np.hypot(g[..., 0], g[..., 1]))


@dataclass(frozen=True)
class Peak:
    """A Gaussian hill of a synthetic terrain: H += height·exp(−((x−cx)/sx)² − ((y−cy)/sy)²)."""

    center_m: tuple[float, float]
    height_m: float
    spread_m: tuple[float, float]


def synthetic_terrain(
    extent_m: tuple[float, float], cell_m: float, peaks: tuple[Peak, ...], base_m: float = 0.0
) -> Terrain:
    """Terrain of Gaussian peaks on a flat base, the way the paper's MATLAB scene is built.

    Args:
        extent_m: (width east, depth north) in metres; the grid covers [0, w] × [0, d].
        cell_m: node spacing in metres.
        peaks: the hills.
        base_m: height of the flat ground.
    """
    w, d = (float(v) for v in extent_m)
    nx = round(w / cell_m) + 1
    ny = round(d / cell_m) + 1
    x = np.linspace(0.0, w, nx)
    y = np.linspace(0.0, d, ny)
    xx, yy = np.meshgrid(x, y)
    h = np.full_like(xx, float(base_m))
    for pk in peaks:
        (cx, cy), (sx, sy) = pk.center_m, pk.spread_m
        h += pk.height_m * np.exp(-(((xx - cx) / sx) ** 2) - ((yy - cy) / sy) ** 2)
    return Terrain(h, dx_m=w / (nx - 1), dy_m=d / (ny - 1), source="synthetic")
