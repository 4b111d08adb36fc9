"""Polygon prisms against boxes: the cost of the obstacle queries over a path through a town.

A town of 500 buildings on a 2 × 2 km grid (footprints 10–40 m, heights 5–30 m) and a path of
1000 samples weaving through it at 0–40 m. Prints, from one run on this machine (named, with its
load), the best-of time of:
- depth (the planner's cost: metres inside the deepest building) of the path against today's
  boxes (``geometry.buildings_depth``) and against the same footprints as polygon prisms
  (``PrismSet.depth``), and the ratio — this project's target is at most 2× the boxes' time;
- the same against the footprints turned by a random angle with their corners cut (octagons, as
  GIS footprints come), which boxes cannot represent;
- signed distance (the checks) for the same three;
- depth for a population of 100 such paths at once (the planner's batch).

    python benchmarks/polygons.py [--buildings 500] [--samples 1000] [--repeat 20]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np


def best_of(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    info = Path("/proc/cpuinfo")
    if info.exists():
        names = [
            ln.split(":", 1)[1].strip()
            for ln in info.read_text().splitlines()
            if ln.startswith("model name")
        ]
        cpu = names[0] if names else cpu
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{platform.node()}: {cpu}, {os.cpu_count()} cores, load {load:.1f}, Python {platform.python_version()}, NumPy {np.__version__}"


def town(n: int, rng):
    """Boxes, the same rectangles as prisms, and turned octagons of the same size."""
    from psoba.geometry import Prism
    from psoba.scene import Building

    side = int(np.ceil(np.sqrt(n)))
    pitch = 2000.0 / side
    boxes, rects, octagons = [], [], []
    for k in range(n):
        cx = (k % side + 0.5) * pitch + rng.uniform(-5, 5)
        cy = (k // side + 0.5) * pitch + rng.uniform(-5, 5)
        w, d = rng.uniform(10, 40, 2)
        h = rng.uniform(5, 30)
        boxes.append(Building((cx, cy), (w, d, h), h, f"b{k}"))
        rect = (
            (cx - w / 2, cy - d / 2),
            (cx + w / 2, cy - d / 2),
            (cx + w / 2, cy + d / 2),
            (cx - w / 2, cy + d / 2),
        )
        rects.append(Prism(rect, h, f"b{k}"))
        a = rng.uniform(0, np.pi)
        c, s = np.cos(a), np.sin(a)
        u = np.array(
            [[-1, -0.6], [-0.6, -1], [0.6, -1], [1, -0.6], [1, 0.6], [0.6, 1], [-0.6, 1], [-1, 0.6]]
        )
        local = u * (w / 2, d / 2)
        ring = local @ np.array([[c, s], [-s, c]]) + (cx, cy)
        octagons.append(Prism(tuple(map(tuple, ring)), h, f"b{k}"))
    return boxes, rects, octagons


def path(samples: int, rng) -> np.ndarray:
    t = np.linspace(0, 1, samples)
    x = 100 + 1800 * t
    y = 1000 + 700 * np.sin(2 * np.pi * t * 1.5 + rng.uniform(0, 1))
    z = 20 + 20 * np.sin(2 * np.pi * t * 7)
    return np.column_stack([x, y, z])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--buildings", type=int, default=500)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()

    from psoba import geometry as g

    rng = np.random.default_rng(0)
    boxes, rects, octagons = town(args.buildings, rng)
    p = path(args.samples, rng)
    sets = {"rectangles": g.PrismSet(rects), "octagons": g.PrismSet(octagons)}
    agree = np.abs(sets["rectangles"].depth(p) - g.buildings_depth(boxes, p)).max()
    inside = int(np.count_nonzero(g.buildings_depth(boxes, p) > 0))
    print(machine())
    print(
        f"{args.buildings} buildings, a path of {args.samples} samples ({inside} inside a building); "
        f"best of {args.repeat}; rectangles as prisms agree with the boxes to {agree:.1e} m"
    )
    box_depth = best_of(lambda: g.buildings_depth(boxes, p), args.repeat)
    box_sd = best_of(lambda: g.buildings_signed_distance(boxes, p), max(3, args.repeat // 4))
    print(f"{'':22s} {'depth (cost)':>14s} {'ratio':>7s} {'signed distance':>16s} {'ratio':>7s}")
    print(
        f"{'boxes':22s} {box_depth * 1e3:11.2f} ms {'1.00×':>7s} {box_sd * 1e3:13.2f} ms {'1.00×':>7s}"
    )
    for name, s in sets.items():
        d = best_of(lambda s=s: s.depth(p), args.repeat)
        sd = best_of(lambda s=s: s.signed_distance(p), max(3, args.repeat // 4))
        label = f"prisms: {name}"
        print(
            f"{label:22s} {d * 1e3:11.2f} ms {d / box_depth:6.2f}× {sd * 1e3:13.2f} ms {sd / box_sd:6.2f}×"
        )
    batch = np.stack([path(args.samples, rng) for _ in range(100)])
    bb = best_of(lambda: g.buildings_depth(boxes, batch), 3)
    bo = best_of(lambda: sets["octagons"].depth(batch), 3)
    print(
        f"a population of 100 paths: boxes {bb * 1e3:.1f} ms, octagon prisms {bo * 1e3:.1f} ms "
        f"({bo / bb:.2f}×)"
    )


if __name__ == "__main__":
    main()
