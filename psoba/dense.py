"""The points a flown polyline is judged at: its own samples, and what could lie between them.

A plan's curve is a polyline of ``PlanParams.curve_samples`` points, uniform in the spline's
parameter, so on a long route its chords can be tens of metres long. Between two samples the
terrain (bilinear between its nodes) can rise by a whole ridge one cell wide, and a thin
obstacle can stand. :func:`checked_points` adds, on every chord, the points where it crosses a
grid line of the terrain (on a grid line the bilinear surface is linear between two nodes, so a
crest on a node line is read exactly; within a cell only its small saddle term is left between
the points), and points along any chord longer than half the thinnest obstacle
(``Scene.obstacle_widths``), so that none fits between two of them. The plan's feasibility
(``psoba.planner``) and the planned checks (``validation.checks``) are taken on these points.
"""

from __future__ import annotations

import numpy as np

MAX_POINTS = 2_000_000  # beyond: the subdivision for thin obstacles is coarsened to fit


def _grid_crossings(p: np.ndarray, origin: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    """(chord index, parameter in (0, 1)) of every crossing of the chords of the coordinate
    ``p`` (K,) with the lines ``origin + i·step``."""
    a, b = (p[:-1] - origin) / step, (p[1:] - origin) / step
    lo = np.floor(np.minimum(a, b)) + 1.0  # the first line strictly after the lower end
    hi = np.ceil(np.maximum(a, b)) - 1.0  # the last strictly before the upper end
    count = np.maximum(hi - lo + 1.0, 0.0).astype(np.int64)
    chord = np.repeat(np.arange(len(a)), count)
    if not chord.size:
        return chord, np.zeros(0)
    first = np.repeat(np.cumsum(count) - count, count)
    line = lo[chord] + (np.arange(chord.size) - first)
    return chord, (line - a[chord]) / (b[chord] - a[chord])


def checked_points(points: np.ndarray, scene) -> np.ndarray:
    """``points`` (K, 3), a polyline, with the points between its samples where a hard
    constraint could hide (module docstring), in order along it."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return p
    t = scene.terrain
    chords, params = [], []
    for axis, origin, step in ((0, t.x0_m, t.dx_m), (1, t.y0_m, t.dy_m)):
        c, s = _grid_crossings(p[:, axis], origin, step)
        chords.append(c)
        params.append(s)
    widths = [w for _, w in scene.obstacle_widths() if w > 0]
    if widths:
        length = np.linalg.norm(np.diff(p, axis=0), axis=1)
        step = 0.5 * min(widths)
        total = float(length.sum()) / step
        if total > MAX_POINTS:
            step *= total / MAX_POINTS
        n = np.maximum(np.ceil(length / step) - 1.0, 0.0).astype(np.int64)
        c = np.repeat(np.arange(len(n)), n)
        if c.size:
            first = np.repeat(np.cumsum(n) - n, n)
            chords.append(c)
            params.append((np.arange(c.size) - first + 1.0) / (n[c] + 1.0))
    chord = np.concatenate([np.arange(len(p)), *chords])
    s = np.concatenate([np.zeros(len(p)), *params])
    order = np.lexsort((s, chord))
    chord, s = chord[order], s[order]
    inner = chord < len(p) - 1
    out = p[chord].copy()
    out[inner] += s[inner, None] * (p[chord[inner] + 1] - p[chord[inner]])
    return out
