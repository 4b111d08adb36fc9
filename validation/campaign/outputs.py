"""A campaign's files: campaign.json, campaign.csv, the plots, and the recording of every path.

``write_outputs`` writes them into a staging folder (``campaign.partial.json``/``.csv`` only, for
an interrupted campaign); the command moves them into place when all are written.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .stats import ROW_METRICS

if TYPE_CHECKING:
    from .run import CampaignResult

CAMPAIGN_FORMAT = 1
CSV_COLUMNS = (
    "scene",
    "algorithm",
    "run",
    "seed",
    "status",
    *ROW_METRICS,
    "chosen_cost",  # with flight: the chosen attempt's plan, beside the first plan's figures
    "chosen_length_m",
    "plan_time_total_s",  # every plan the run made
    "nfev_total",
    "dispersion_flights",
    "dispersion_flyable",
    "flyable_probability",
    "dispersion_failures",
    "iterations",
    "exit_status",
    "failed_checks",
    "replan_outcome",
    "plan_message",
    "wall_s",
    "error",
)
PLOTS = ("convergence.png", "fitness.png", "clearance.png", "convergence_evaluations.png")


def campaign_json(result: CampaignResult) -> dict:
    """campaign.json: the spec, the seeds, the executor, the summary and every row."""
    from ..pipeline import _versions

    spec = asdict(result.spec)
    spec["wind"] = None if result.spec.wind is None else asdict(result.spec.wind)
    return {
        "format": CAMPAIGN_FORMAT,
        "spec": spec,
        "seeds": result.spec.seeds(),
        "executor": result.workers,
        "wall_s": result.wall_s,
        "interrupted": result.interrupted,
        "versions": _versions(),
        "summary": result.summary,
        "rows": result.rows,
    }


def runs_planned(doc: dict) -> int | None:
    """The runs a campaign's spec asks for (runs × algorithms), or None if it does not say."""
    spec = doc.get("spec") if isinstance(doc.get("spec"), dict) else {}
    runs, algs = spec.get("runs"), spec.get("algorithms")
    if isinstance(runs, bool) or not isinstance(runs, int) or not isinstance(algs, list | tuple):
        return None
    return runs * len(algs)


def runs_not_finished(doc: dict) -> int:
    """The runs an interrupted campaign (its campaign.partial.json) did not finish; 0 for a
    complete one."""
    planned = runs_planned(doc)
    if not doc.get("interrupted") or planned is None:
        return 0
    return max(0, planned - len(doc.get("rows") or []))


def write_csv(path, rows: list[dict]) -> None:
    import csv

    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in CSV_COLUMNS})


def best_at_evaluations(rows: list[dict], grid: np.ndarray) -> np.ndarray:
    """(runs, len(grid)): each run's best-so-far fitness once it had made k evaluations, for k in
    ``grid`` (NaN before its initial population was evaluated or after its budget ran out)."""
    out = np.full((len(rows), grid.size), np.nan)
    for i, r in enumerate(rows):
        n, h = np.asarray(r["nfev_history"]), np.asarray(r["history"])
        k = np.searchsorted(n, grid, side="right") - 1
        ok = (k >= 0) & (grid <= n[-1])
        out[i, ok] = h[k[ok]]
    return out


def _convergence_against_evaluations(ax, ok: list[dict], algs, colours) -> None:
    for a in algs:
        rs = [r for r in ok if r["algorithm"] == a and r.get("nfev_history")]
        if not rs:
            continue
        lo = max(r["nfev_history"][0] for r in rs)
        hi = min(r["nfev_history"][-1] for r in rs)  # where every run of it is still running
        grid = np.linspace(lo, hi, 200)
        b = best_at_evaluations(rs, grid)
        q1, med, q3 = np.percentile(b, [25, 50, 75], axis=0)
        ax.plot(grid, med, label=f"{a.upper()} (median of {len(rs)})", color=colours[a])
        ax.fill_between(grid, q1, q3, alpha=0.2, color=colours[a])


def write_plots(folder, result: CampaignResult) -> list:
    """convergence.png (Figures 6/10 of the paper: best against iterations), fitness.png,
    clearance.png, convergence_evaluations.png (best against evaluated paths)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    ok = [r for r in result.rows if r["status"] == "ok"]
    algs = result.spec.algorithms
    colours = dict(zip(algs, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    out = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for a in algs:
        hs = [r["history"] for r in ok if r["algorithm"] == a]
        if not hs:
            continue
        h = np.array([x[: min(map(len, hs))] for x in hs])  # an evaluation budget: unequal lengths
        it = np.arange(h.shape[1])
        lo, med, hi = np.percentile(h, [25, 50, 75], axis=0)
        ax.plot(it, med, label=f"{a.upper()} (median of {len(h)})", color=colours[a])
        ax.fill_between(it, lo, hi, alpha=0.2, color=colours[a])
    ax.set_xlabel("iteration")
    ax.set_ylabel("best fitness so far")
    ax.set_yscale("log")
    ax.set_title(f"Convergence on {result.spec.scene} (median, band: interquartile range)")
    ax.legend()
    fig.tight_layout()
    p = folder / PLOTS[0]
    fig.savefig(p, dpi=110)
    plt.close(fig)
    out.append(p)
    for name, key, label in (
        (PLOTS[1], "cost", "final fitness"),
        (PLOTS[2], "min_terrain_clearance_m", "minimum terrain clearance (m)"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        data = [
            [r[key] for r in ok if r["algorithm"] == a and r.get(key) is not None] for a in algs
        ]
        keep = [(a, d) for a, d in zip(algs, data, strict=True) if d]
        if keep:
            ax.boxplot(
                [d for _, d in keep], tick_labels=[a.upper() for a, _ in keep], showmeans=True
            )
        ax.set_ylabel(label)
        ax.set_title(
            f"{label} per algorithm on {result.spec.scene} ({'flown' if result.spec.fly and key != 'cost' else 'planned'})"
        )
        fig.tight_layout()
        p = folder / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    _convergence_against_evaluations(ax, ok, algs, colours)
    ax.set_xlabel("evaluated paths")
    ax.set_ylabel("best fitness so far")
    ax.set_yscale("log")
    ax.set_title(f"Convergence on {result.spec.scene} against evaluations (median, IQR band)")
    ax.legend()
    fig.tight_layout()
    p = folder / PLOTS[3]
    fig.savefig(p, dpi=110)
    plt.close(fig)
    out.append(p)
    return out


def write_paths_recording(path, result: CampaignResult) -> None:
    """One Rerun recording with every planned path of the campaign over the scene."""
    import rerun as rr

    from psoba.scene import load_scene

    from ..recording import _terrain_mesh

    sc = load_scene(result.spec.scene)
    rec = rr.RecordingStream("psoba-flight-campaign")
    rec.save(path)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    v, t, c = _terrain_mesh(sc.terrain)
    rec.log(
        "world/terrain",
        rr.Mesh3D(vertex_positions=v, triangle_indices=t, vertex_colors=c),
        static=True,
    )
    for a in result.spec.algorithms:
        strips = [r["curve"] for r in result.rows if r["status"] == "ok" and r["algorithm"] == a]
        if strips:
            rec.log(f"paths/{a}", rr.LineStrips3D(strips), static=True)
    rec.flush()
    rec.disconnect()


def write_outputs(folder, result: CampaignResult, data: dict, recording: bool) -> list[Path]:
    """Every file of the campaign in ``folder``; ``data`` is campaign.json's content (with its
    gates). Returns the paths written, campaign.json's first."""
    folder = Path(folder)
    suffix = ".partial" if result.interrupted else ""
    jp = folder / f"campaign{suffix}.json"
    jp.write_text(json.dumps(data, indent=1, default=float) + "\n", encoding="utf-8")
    cp = folder / f"campaign{suffix}.csv"
    write_csv(cp, result.rows)
    written = [jp, cp]
    if not result.interrupted:
        written += write_plots(folder, result)
        if recording:
            write_paths_recording(folder / "campaign.rrd", result)
            written.append(folder / "campaign.rrd")
    return written
