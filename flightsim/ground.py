"""The terrain height under the vehicle, one point at a time, for the flight loop."""

from __future__ import annotations


class Ground:
    """Bilinear terrain height at one point at a time, caching the current cell's coefficients.

    Comparisons rather than min/max calls, and the grid's numbers held here: this runs every step.
    """

    def __init__(self, terrain) -> None:
        self.coef = terrain._coef
        self.x0, self.y0, self.dx, self.dy = terrain.x0_m, terrain.y0_m, terrain.dx_m, terrain.dy_m
        ny, self.nx = terrain.shape
        self.fx_max, self.fy_max = self.nx - 1.0, ny - 1.0
        self.i_max, self.j_max = self.nx - 2, ny - 2
        self.cell = (-1, -1)
        self.c = (0.0, 0.0, 0.0, 0.0)

    def __call__(self, x: float, y: float) -> float:
        fx = (x - self.x0) / self.dx
        fx = 0.0 if fx < 0.0 else (self.fx_max if fx > self.fx_max else fx)
        fy = (y - self.y0) / self.dy
        fy = 0.0 if fy < 0.0 else (self.fy_max if fy > self.fy_max else fy)
        i, j = int(fx), int(fy)
        if i > self.i_max:
            i = self.i_max
        if j > self.j_max:
            j = self.j_max
        if (i, j) != self.cell:
            self.cell = (i, j)
            self.c = tuple(self.coef[j * (self.nx - 1) + i].tolist())
        tx, ty = fx - i, fy - j
        c0, c1, c2, c3 = self.c
        return c0 + tx * (c1 + ty * c3) + ty * c2
