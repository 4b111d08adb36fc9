"""Campaign scaling: 100 planning runs on ``paper`` with 1 and with 2 local workers, and Dask.

In one run on this machine: the same campaign (PSOBA, the paper's parameters, plan only,
``--runs`` seeded runs) on a process pool of 1 worker and of 2 workers (target speed-up ≥ 1.7×
on 2 cores), then on a Dask ``LocalCluster`` of 2 single-threaded worker processes; prints the
wall times, the speed-up, and the Dask path's overhead per run against the 2-worker pool.

    python benchmarks/campaign_scaling.py --runs 100
"""

from __future__ import annotations

import argparse
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--scene", default="paper")
    args = ap.parse_args()

    from validation.campaign import CampaignSpec, make_executor, run_campaign

    spec = CampaignSpec(args.scene, ("psoba",), runs=args.runs, fly=False)
    walls = {}
    results = {}
    for workers in (1, 2):
        ex, close = make_executor(workers)
        try:
            ex.submit(int, 0).result()  # start the pool before timing
            t = time.perf_counter()
            results[workers] = run_campaign(spec, ex, str(workers))
            walls[workers] = time.perf_counter() - t
        finally:
            close()
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        dask = None
    else:
        with (
            LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster,
            Client(cluster) as client,
        ):
            ex = client.get_executor()
            ex.submit(int, 0).result()
            t = time.perf_counter()
            results["dask"] = run_campaign(spec, ex, "dask")
            dask = time.perf_counter() - t
    same = [r["cost"] for r in results[1].rows] == [r["cost"] for r in results[2].rows]
    print(f"{args.runs} PSOBA planning runs on {args.scene} (population 100, 50 iterations):")
    print(f"  1 worker  {walls[1]:7.1f} s")
    print(
        f"  2 workers {walls[2]:7.1f} s   speed-up {walls[1] / walls[2]:.2f}× (target ≥ 1.7×); identical results: {same}"
    )
    if dask is not None:
        print(
            f"  Dask LocalCluster, 2 worker processes {dask:7.1f} s   overhead against the 2-worker pool "
            f"{(dask - walls[2]) / args.runs * 1e3:+.0f} ms per run"
        )


if __name__ == "__main__":
    main()
