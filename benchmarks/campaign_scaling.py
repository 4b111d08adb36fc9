"""Campaign scaling: 100 planning runs on ``paper`` with 1 and with 2 local workers, and Dask.

In one run on this machine: the same campaign (PSOBA, the paper's parameters, plan only,
``--runs`` seeded runs) on a process pool of 1 worker and of 2 workers (target speed-up ≥ 1.7×
on 2 cores), then on a Dask ``LocalCluster`` of 2 single-threaded worker processes, started as
the campaign starts one (``local_dask_cluster``: the nanny leaves ``MALLOC_TRIM_THRESHOLD_``
unset); prints the wall times, the speed-up, the Dask path's overhead per run against the
2-worker pool and its ratio (target: within 10 %), and the machine. Beside each wall time, the
CPU time its worker processes spent (every descendant of this process, nannies included): on
cores others share, wall times follow their load, the CPU time a run costs much less so.

    python benchmarks/campaign_scaling.py --runs 100
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import time


def _children_cpu_s() -> float:
    """CPU seconds used so far by this process's live descendants (nan without psutil)."""
    try:
        import psutil
    except ImportError:
        return float("nan")
    total = 0.0
    for p in psutil.Process().children(recursive=True):
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--scene", default="paper")
    args = ap.parse_args()

    from validation.campaign import CampaignSpec, make_executor, run_campaign
    from validation.campaign.run import local_dask_cluster

    spec = CampaignSpec(args.scene, ("psoba",), runs=args.runs, fly=False)
    walls, cpus, results = {}, {}, {}
    for workers in (1, 2):
        ex, close = make_executor(workers)
        try:
            ex.submit(int, 0).result()  # start the pool before timing
            t, c = time.perf_counter(), _children_cpu_s()
            results[workers] = run_campaign(spec, ex, str(workers))
            walls[workers] = time.perf_counter() - t
            cpus[workers] = _children_cpu_s() - c
        finally:
            close()
    try:
        from distributed import Client
    except ImportError:
        dask = None
    else:
        with local_dask_cluster(2, dashboard_address=None) as cluster, Client(cluster) as client:
            ex = client.get_executor()
            ex.submit(int, 0).result()
            # the pool's workers are forks of this process and have its modules; these import
            # theirs before the clock starts
            for name in ("validation.campaign.run", "psoba.planner"):
                client.run(importlib.import_module, name)
            t, c = time.perf_counter(), _children_cpu_s()
            results["dask"] = run_campaign(spec, ex, "dask")
            dask = time.perf_counter() - t
            cpus["dask"] = _children_cpu_s() - c
    same = [r["cost"] for r in results[1].rows] == [r["cost"] for r in results[2].rows]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"{args.runs} PSOBA planning runs on {args.scene} (population 100, 50 iterations); "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load {load:.2f}:"
    )
    n = args.runs
    print(f"  1 worker  {walls[1]:7.1f} s   (workers' CPU {cpus[1] / n:.2f} s a run)")
    print(
        f"  2 workers {walls[2]:7.1f} s   (workers' CPU {cpus[2] / n:.2f} s a run)   speed-up "
        f"{walls[1] / walls[2]:.2f}× (target ≥ 1.7×); identical results: {same}"
    )
    if dask is not None:
        same_dask = [r["cost"] for r in results["dask"].rows] == [
            r["cost"] for r in results[2].rows
        ]
        print(
            f"  Dask LocalCluster, 2 worker processes {dask:7.1f} s   (workers' CPU "
            f"{cpus['dask'] / n:.2f} s a run)   against the 2-worker pool: wall "
            f"{(dask - walls[2]) / n * 1e3:+.0f} ms a run, {100 * (dask / walls[2] - 1):+.1f} %; "
            f"CPU {100 * (cpus['dask'] / cpus[2] - 1):+.1f} % (target within 10 %); identical "
            f"results: {same_dask}"
        )


if __name__ == "__main__":
    main()
