"""Planner-only reproduction of the paper's Tables 3 and 4, through the campaign library.

BA, DEBA, PSO and PSOBA with the paper's parameters (population 100, 50 iterations, 50 nodes) on
the ``paper`` scene (Table 3) and on ``real_dem`` (Table 4; the paper's own survey is not
available, ours is the Jacksboro DEM), ``--runs`` runs each, seeds from one ``SeedSequence``
shared by all algorithms (paired: run k of every algorithm starts from the same population).
Prints the paper's columns with 95 % intervals beside the paper's numbers, the percentage
differences it claims, paired rank tests, and the share of feasible smoothed paths. It plans
with ``CampaignSpec``'s default constraints, the paper's soft penalties: it is
``validate campaign --no-fly --constraints soft`` for both scenes, the plans of the soft Tables 3
and 4 (``--constraints soft --replan 0``) for the same seeds, not those of ``validate campaign``'s
own default, hard constraints. Fitness values cannot match the paper's (its cost's scale is
lost), the ordering and the ratios can.

``--budget evaluations`` runs them at equal evaluations instead (every algorithm
``--evaluations`` evaluated paths, by default what ``--iterations`` cost BA and PSO), and
``--iterations 100`` the paper's apparent 100 iterations (its Tables 3 and 4 report final
iterations of 81–100 though its Table 2 gives 50).

    python benchmarks/planner_tables.py --runs 100 --workers 2
    python benchmarks/planner_tables.py --runs 100 --workers 2 --budget evaluations
"""

from __future__ import annotations

import argparse
import os


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--scenes", default="paper,real_dem")
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--budget", choices=("iterations", "evaluations"), default="iterations")
    ap.add_argument("--evaluations", type=int, default=None)
    args = ap.parse_args()

    from validation.campaign import CampaignSpec, make_executor, run_campaign, summary_table

    ex, close = make_executor(args.workers)
    try:
        for scene in args.scenes.split(","):
            spec = CampaignSpec(
                scene,
                runs=args.runs,
                seed=args.seed,
                fly=False,
                iterations=args.iterations,
                budget=args.budget,
                evaluations=args.evaluations,
            )
            res = run_campaign(spec, ex, f"{args.workers} worker(s)")
            table = (
                "Table 3 (synthetic scene)"
                if scene == "paper"
                else "Table 4 (real DEM)"
                if scene == "real_dem"
                else scene
            )
            print(
                f"\n== {scene}: {table}; {args.runs} runs per algorithm, {spec.describe_budget()}, seeds SeedSequence({args.seed}).spawn({args.runs}), "
                f"{args.workers} worker(s), {res.wall_s:.0f} s wall (run times are per run, measured in a worker)"
            )
            print(summary_table(res.summary, scene, fly=False))
            failed = [r for r in res.rows if r["status"] != "ok"]
            if failed:
                print(f"{len(failed)} run(s) failed, first: {failed[0]['error']}")
    finally:
        close()


if __name__ == "__main__":
    main()
