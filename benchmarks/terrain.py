"""Terrain speed: height queries per second, and loading a window of a 3601 × 3601 GeoTIFF.

Prints, from one run on this machine:
- bilinear height queries per second on 10^6 random points, ours against scipy's
  RegularGridInterpolator (linear) on the same grid, and the ratio;
- the time and the peak NumPy memory of loading a 5 × 5 km window of a 3601 × 3601 1-arc-second
  GeoTIFF (written here, geographic, so the window is reprojected), against loading the whole
  tile through the same code, and the ratios.

    python benchmarks/terrain.py
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    import rasterio
    from rasterio.transform import from_origin
    from scipy.interpolate import RegularGridInterpolator

    from psoba.dem import load_dem

    ter = load_dem("builtin:jacksboro")
    rng = np.random.default_rng(0)
    pts = rng.uniform([0, 0], [ter.width_m, ter.depth_m], size=(args.points, 2))
    ny, nx = ter.shape
    xs = ter.x0_m + np.arange(nx) * ter.dx_m
    ys = ter.y0_m + np.arange(ny) * ter.dy_m
    rgi = RegularGridInterpolator(
        (ys, xs), ter.heights_m, method="linear", bounds_error=False, fill_value=None
    )
    ours = best_of(lambda: ter.height(pts), args.repeat)
    peer = best_of(lambda: rgi(pts[:, ::-1]), args.repeat)
    diff = np.max(np.abs(ter.height(pts) - rgi(pts[:, ::-1])))
    print(
        f"height queries  ours {args.points / ours / 1e6:7.2f} M points/s   "
        f"scipy RegularGridInterpolator {args.points / peer / 1e6:7.2f} M points/s   "
        f"ratio {peer / ours:5.2f}×   (max difference {diff:.2e} m)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "N36W085_1arcsec.tif"
        n = 3601
        res = 1 / 3600
        r, c = np.mgrid[0:n, 0:n].astype(np.float32)
        elev = (400 + 200 * np.sin(r / 300) * np.cos(c / 250) + 0.01 * r).astype(np.float32)
        del r, c
        with rasterio.open(
            path,
            "w",
            driver="GTiff",
            height=n,
            width=n,
            count=1,
            dtype="float32",
            crs="EPSG:4326",
            transform=from_origin(-85.0, 37.0, res, res),
            tiled=True,
            blockxsize=256,
            blockysize=256,
        ) as ds:
            ds.write(elev, 1)
        del elev
        size_mb = path.stat().st_size / 1e6

        def load(window):
            tracemalloc.start()
            t = time.perf_counter()
            tr = load_dem(str(path), window_m=window)
            dt = time.perf_counter() - t
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            return dt, peak, tr.shape

        load((40_000.0, 50_000.0, 45_000.0, 55_000.0))  # warm GDAL up
        w_t, w_mem, w_shape = load((40_000.0, 50_000.0, 45_000.0, 55_000.0))
        f_t, f_mem, f_shape = load(None)
        print(
            f"3601 × 3601 GeoTIFF ({size_mb:.0f} MB): 5 × 5 km window {w_shape} in {w_t * 1e3:.0f} ms, "
            f"peak {w_mem / 1e6:.1f} MB;  whole tile {f_shape} in {f_t * 1e3:.0f} ms, peak {f_mem / 1e6:.0f} MB;  "
            f"window is {f_t / w_t:.0f}× faster and {f_mem / max(w_mem, 1):.0f}× smaller"
        )


if __name__ == "__main__":
    main()
