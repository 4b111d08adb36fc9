"""``validate compare A B``: two runs (or two campaigns) side by side, judged by tolerances.

    validate compare runs/real_dem-psoba-1 runs/real_dem-psoba-2 --gates ci.toml --out cmp.rrd
    validate compare old/report.json new/report.json
    validate compare runs/campaign-paper-1 runs/campaign-paper-2 --gates campaign_gates.toml

A and B are run folders (``report.json`` with its ``flight.npz``), report files, or two campaign
folders (``campaign.json``, or an interrupted one's ``campaign.partial.json``). Printed first: the settings that differ (scene file and DEM SHA-256,
the GIS files', vehicle, sensors, wind and weather, seeds, planner, gains, limits, package
versions, the command); then every metric and every check: A, B, B − A and whether B moved
beyond its tolerance. A is the reference: the tolerances are those of ``--gates`` (its
``[baseline]`` table; for runs without one, ``validation.gates.TOLERANCES``, as ``validate
--baseline`` uses), judged as ``validate --baseline A`` judges B: worse by more than
``abs + rel·|A|`` fails; better never does. A flyable A with an unflyable B fails, and so does a
check B fails that A passed.

For two runs it writes one Rerun recording (``--out``, default
``runs/compare-<A>-vs-<B>.rrd``; :mod:`validation.compare_recording`) from their flight.npz.

Exit status: 0 nothing moved beyond its tolerance; 1 something did; 2 bad input (not a run or a
campaign folder, A and B of different kinds, a bad gates file). Runs of different scenes are
compared all the same, and said so loudly (stderr and the table's first line); so is an
interrupted campaign, whose runs not finished are counted (``runs not finished``: more in B fails).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from psoba.errors import InputError

from .dossier import run_id
from .dossier_data import FLIGHT_FILE, FlightData, read_flight_data
from .gates import TOLERANCES, direction, tolerance_check, value_of

EXIT_OK, EXIT_FAIL = 0, 1
# settings of a run: report sections and keys (dotted) whose values say how it was made
RUN_SETTINGS = ("scene", "vehicle", "sensors", "wind", "weather", "algorithm", "seed", "limits",
                "plan.population", "plan.iterations", "plan.nodes", "provenance", "versions")  # fmt: skip
NOT_SETTINGS = ("provenance.created_utc", "provenance.argv")  # always differ, or said otherwise
RUN_METRICS = ("plan", "flight", "robustness", "timings_s")
NOT_METRICS = ("plan.population", "plan.iterations", "plan.nodes", "plan.violations",
               "robustness.flights", "robustness.worst", "robustness.distributions")  # fmt: skip


@dataclass(frozen=True)
class Side:
    """One side of the comparison: a run's report (and flight.npz) or a campaign's json."""

    kind: str  # "run" | "campaign"
    path: Path
    doc: dict
    flight: FlightData | None = None

    @property
    def label(self) -> str:
        return self.path.name if self.path.name not in ("", ".") else str(self.path)


@dataclass
class Row:
    name: str
    a: object
    b: object
    status: str = ""  # "", "ok", "WORSE", "better", "now fails", "now passes", "differs"
    failed: bool = False

    @property
    def diff(self) -> float | None:
        a, b = value_of(self.a), value_of(self.b)
        return None if a is None or b is None else b - a


def load_side(text: str) -> Side:
    """A run folder, a report file, or a campaign folder or file; InputError otherwise."""
    from .campaign.outputs import CAMPAIGN_FORMAT
    from .files import read_json
    from .pipeline import REPORT_FORMAT

    p = Path(text)
    if p.is_dir():
        if (p / "report.json").is_file():
            p = p / "report.json"
        elif (p / "campaign.json").is_file():
            p = p / "campaign.json"
        elif (p / "campaign.partial.json").is_file():  # an interrupted campaign: said so
            p = p / "campaign.partial.json"
        else:
            raise InputError(
                f"{text} is not a run folder: it holds no report.json (nor campaign.json); give a "
                "folder written by validate or validate campaign, or a report.json"
            )
    elif not p.exists():
        raise InputError(f"{text} not found; give a run folder or a report.json")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(
            f"{p}: not readable JSON ({exc}); give a report.json or campaign.json"
        ) from None
    if isinstance(doc, dict) and "spec" in doc and "summary" in doc:
        doc = read_json(
            p,
            "campaign",
            "validate campaign (its campaign.json)",
            ("format", "spec", "summary"),
            CAMPAIGN_FORMAT,
        )
        return Side("campaign", p.parent, doc)
    doc = read_json(
        p, "report", "validate (its report.json)", ("format", "scene", "checks"), REPORT_FORMAT
    )
    checks = doc["checks"]
    if not isinstance(checks, list) or not all(
        isinstance(c, dict) and isinstance(c.get("id"), str) for c in checks
    ):
        raise InputError(
            f'{p}: not a report ("checks" is {json.dumps(checks)[:40]}, not a list of checks '
            'with an "id" each); give a report.json written by validate'
        )
    fd = read_flight_data(p.parent / FLIGHT_FILE)
    if fd is not None and str(fd.get("run")) != run_id(doc):  # another run's flight.npz
        fd = None
    return Side("run", p.parent, doc, fd)


def _no_flight(s: Side) -> str:
    """Why a run's flight cannot be drawn: no flight.npz, one that is not its own, or no flight."""
    f = s.path / FLIGHT_FILE
    if s.flight is not None:
        return f"has no flown flight in its {FLIGHT_FILE}"
    if not f.exists():
        return f"has no {FLIGHT_FILE}"
    return f"has a {FLIGHT_FILE} that cannot be read as one or is another run's"


def leaves(d, prefix: str = ""):
    """(dotted name, value) of every scalar in nested dicts; lists are values."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from leaves(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, d


def _pick(doc: dict, keys, skip) -> dict:
    out = {}
    for key in keys:
        v = doc
        for part in key.split("."):
            v = v.get(part) if isinstance(v, dict) else None
        for name, val in leaves(v, key):
            if not any(name == s or name.startswith(s + ".") for s in skip):
                out[name] = val
    return out


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def setting_rows(a: dict, b: dict, keys, skip=NOT_SETTINGS) -> tuple[list[Row], int]:
    """The settings that differ, and how many are the same."""
    sa, sb = _pick(a, keys, skip), _pick(b, keys, skip)
    names = list(dict.fromkeys([*sa, *sb]))
    rows = [
        Row(n, sa.get(n), sb.get(n), "differs") for n in names if not _same(sa.get(n), sb.get(n))
    ]
    return rows, len(names) - len(rows)


def judge(row: Row, tol) -> Row:
    """``row`` judged by its tolerance (abs, rel) against A (the module docstring)."""
    if tol is None:
        return row
    a, b = value_of(row.a), value_of(row.b)
    c = tolerance_check(row.name, b, a, tol, direction(row.name), "missing in B")
    if c is None:
        return row
    allowed = tol[0] + tol[1] * abs(a)
    if not c.passed:
        row.status, row.failed = f"WORSE (tolerance {allowed:.3g})", True
    elif b is not None and abs(b - a) > allowed:
        row.status = f"better (tolerance {allowed:.3g})"
    else:
        row.status = "ok"
    return row


def run_rows(A: Side, B: Side, tolerances) -> list[Row]:
    """Every metric (numbers and flags) and every check of two reports, judged."""
    ma, mb = _pick(A.doc, RUN_METRICS, NOT_METRICS), _pick(B.doc, RUN_METRICS, NOT_METRICS)
    rows = []
    for n in dict.fromkeys([*ma, *mb]):
        va, vb = ma.get(n), mb.get(n)
        if va is None and vb is None:
            continue
        tol = tolerances.get(n)
        if any(isinstance(v, list | str) for v in (va, vb)):  # texts and lists: when they differ
            if tol is not None and value_of(va) is not None:  # a number A has and B does not
                rows.append(judge(Row(n, va, vb), tol))
            elif not _same(va, vb):
                rows.append(Row(n, va, vb, "differs"))
            continue
        rows.append(judge(Row(n, va, vb), tol))
    va, vb = A.doc.get("verdict"), B.doc.get("verdict")
    bad = va == "flyable" and vb != "flyable"
    rows.append(Row("verdict", va, vb, "WORSE" if bad else ("ok" if va == vb else "better"), bad))
    ca = {c["id"]: c for c in A.doc.get("checks") or []}
    cb = {c["id"]: c for c in B.doc.get("checks") or []}
    for cid in dict.fromkeys([*ca, *cb]):
        a, b = ca.get(cid), cb.get(cid)
        pa, pb = (a or {}).get("passed"), (b or {}).get("passed")
        status, failed = "", False
        if pb is False and pa is not False:
            status, failed = "now fails", True
        elif pa is False and pb is True:
            status = "now passes"
        elif pa is False and pb is False:
            status = "fails in both"
        rows.append(
            Row(f"check {cid}", (a or {}).get("value"), (b or {}).get("value"), status, failed)
        )
    return rows


def campaign_rows(A: Side, B: Side, tolerances) -> list[Row]:
    """Every summary metric of each algorithm of two campaigns, judged; the runs that failed."""
    from .campaign.gates import metric_direction

    sa = (A.doc.get("summary") or {}).get("algorithms") or {}
    sb = (B.doc.get("summary") or {}).get("algorithms") or {}
    rows = []
    for alg in dict.fromkeys([*sa, *sb]):
        ma, mb = sa.get(alg) or {}, sb.get(alg) or {}
        for m in dict.fromkeys([*ma, *mb]):
            va, vb = ma.get(m), mb.get(m)
            if isinstance(va, dict | list) or isinstance(vb, dict | list):
                continue
            row = Row(f"{alg}.{m}", va, vb)
            tol = tolerances.get((alg, m)) or tolerances.get(("*", m))
            if tol is not None:
                a, b = value_of(va), value_of(vb)
                c = tolerance_check(row.name, b, a, tol, metric_direction(alg, m), "missing in B")
                if c is not None:
                    row.status, row.failed = ("ok", False) if c.passed else ("WORSE", True)
            rows.append(row)
    from .campaign.outputs import runs_not_finished

    na, nb = (sum(r.get("status") != "ok" for r in s.doc.get("rows") or []) for s in (A, B))
    ua, ub = runs_not_finished(A.doc), runs_not_finished(B.doc)
    for name, a, b in (("failed runs", na, nb), ("runs not finished", ua, ub)):
        if name == "failed runs" or a or b:  # an interrupted campaign's, counted as failing
            rows.append(Row(name, a, b, "WORSE" if b > a else "ok" if a == b else "better", b > a))
    return rows


def interrupted_warning(side: Side, which: str) -> str | None:
    """The line that says a campaign side was interrupted (a campaign.partial.json), or None."""
    from .campaign.outputs import runs_not_finished, runs_planned

    if side.kind != "campaign" or not side.doc.get("interrupted"):
        return None
    left, planned = runs_not_finished(side.doc), runs_planned(side.doc)
    of = f"{planned - left} of its {planned} runs finished" if planned else "some runs finished"
    return (
        f"WARNING: {which} ({side.path}) is an interrupted campaign ({of}): its figures are "
        "of the finished runs; the others are counted as not finished"
    )


# ------------------------------------------------------------------ text
def show(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else "—"
    if isinstance(v, int):
        return str(v)
    return v if isinstance(v, str) else json.dumps(v, ensure_ascii=False)


def table(rows: list[Row]) -> str:
    """One line a row (name, A, B, B − A, status); values too wide for a column on lines of
    their own below the name."""
    if not rows:
        return "  (none)"
    w = max(24, min(44, max(len(r.name) for r in rows)))
    out = []
    for r in rows:
        a, b, d = show(r.a), show(r.b), r.diff
        if max(len(a), len(b)) > 16:
            out += [f"  {r.name:<{w}} {'':>16} {'':>16} {'':>12}  {r.status}".rstrip(),
                    f"      A  {a}", f"      B  {b}"]  # fmt: skip
            continue
        diff = "" if d is None or isinstance(r.a, bool) else f"{d:+.4g}"
        out.append(f"  {r.name:<{w}} {a:>16} {b:>16} {diff:>12}  {r.status}".rstrip())
    return "\n".join(out)


def _scene_id(side: Side) -> tuple[str | None, str | None]:
    """The scene's name and its file's SHA-256 (None where the report has none)."""
    if side.kind == "campaign":
        return (side.doc.get("spec") or {}).get("scene"), None
    sc = side.doc.get("scene") or {}
    return sc.get("name"), (side.doc.get("provenance") or {}).get("scene_sha256")


def same_scene(A: Side, B: Side) -> bool:
    """The same scene name, and the same scene file where both reports hash it."""
    (na, ha), (nb, hb) = _scene_id(A), _scene_id(B)
    return na == nb and (ha is None or hb is None or ha == hb)


def _parser():
    from .cli import Parser

    p = Parser(
        prog="validate compare",
        description="Two runs (or campaigns) side by side, judged by the tolerances of a gates file.",
    )
    p.add_argument(
        "a", metavar="A", help="the reference: a run folder, a report.json or a campaign folder"
    )
    p.add_argument("b", metavar="B", help="the run compared with it (of the same kind)")
    p.add_argument(
        "--gates",
        metavar="FILE",
        help="gates file whose [baseline] tolerances judge B against A (a campaign gates file for campaigns)",
    )
    p.add_argument(
        "--out",
        metavar="FILE.rrd",
        help="the joint Rerun recording (default runs/compare-<A>-vs-<B>.rrd)",
    )
    p.add_argument("--no-recording", action="store_true", help="do not write the joint recording")
    p.add_argument(
        "--apart",
        type=float,
        metavar="M",
        help="tracks more than M metres apart have parted (default: A's minimum clearance)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p  # fmt: skip


def compare_main(argv: list[str]) -> int:
    """``validate compare``: see the module docstring."""
    from .files import check_recording_file

    args = _parser().parse_args(argv)
    A, B = load_side(args.a), load_side(args.b)
    if A.kind != B.kind:
        raise InputError(
            f"{args.a} is a {A.kind} and {args.b} a {B.kind}; compare two runs or two campaigns"
        )
    if args.apart is not None and not (math.isfinite(args.apart) and args.apart > 0):
        raise InputError(f"--apart {args.apart}: give a distance in metres above 0")
    if A.kind == "run":
        from .gates import load_gates

        gates = load_gates(args.gates) if args.gates else None
        tolerances = gates.tolerances if gates and gates.tolerances else TOLERANCES
        settings, same = setting_rows(A.doc, B.doc, RUN_SETTINGS)
        rows = run_rows(A, B, tolerances)
    else:
        from .campaign.gates import load_campaign_gates

        tolerances = load_campaign_gates(args.gates).tolerances if args.gates else {}
        settings, same = setting_rows(A.doc, B.doc, ("spec", "versions"))
        rows = campaign_rows(A, B, tolerances)
    rec = None
    if A.kind == "run" and not args.no_recording:
        rec = Path(args.out) if args.out else Path("runs") / f"compare-{A.label}-vs-{B.label}.rrd"
        if rec.resolve() in {A.path.resolve() / "report.json", B.path.resolve() / "report.json"}:
            raise InputError(f"--out {rec} is one of the reports compared; give another file")
        for side, run in (("A", A), ("B", B)):  # its recording, flight.npz, exports: its own
            if rec.exists() and rec.resolve().parent == run.path.resolve():
                raise InputError(
                    f"--out {rec} would overwrite a file of run {side}'s folder {run.path}; "
                    "give a file outside the runs compared"
                )
        check_recording_file(rec, "--out", f"compare-{A.label}-vs-{B.label}.rrd")
    ok = not any(r.failed for r in rows)
    lines = []
    if not same_scene(A, B):
        (na, ha), (nb, hb) = _scene_id(A), _scene_id(B)
        what = (
            f"{na} and {nb}"
            if na != nb
            else f"two files of {na}: SHA-256 {show(ha)[:12]}… and {show(hb)[:12]}…"
        )
        warn = f"WARNING: A and B are of different scenes ({what}): their figures describe different missions"
        print(f"validate compare: {warn}", file=sys.stderr)
        lines.append(warn)
    for side, which in ((A, "A"), (B, "B")):
        if warn := interrupted_warning(side, which):
            print(f"validate compare: {warn}", file=sys.stderr)
            lines.append(warn)
    lines += [f"A          {A.path}  ({A.kind})", f"B          {B.path}  ({B.kind})",
              f"settings that differ ({len(settings)}; {same} the same)", table(settings),
              f"metrics and checks: A, B, B − A and B against the tolerances of {args.gates or ('validation.gates.TOLERANCES' if A.kind == 'run' else 'none (give --gates)')}",
              table(rows)]  # fmt: skip
    partings = []
    if rec is not None:
        missing = [s for s in (A, B) if s.flight is None or not s.flight.flown]
        if missing:
            why = "; ".join(f"{s.label} {_no_flight(s)}" for s in missing)
            lines.append(f"recording  not written: {why}")
        else:
            from .compare_recording import write_compare_recording

            apart = args.apart or max(
                0.5, float((A.doc.get("scene") or {}).get("min_clearance_m") or 0.5)
            )
            partings = write_compare_recording(rec, A, B, apart)
            lines += [f"tracks     {p}" for p in partings] or [
                f"tracks     never more than {apart:g} m apart"
            ]
            lines.append(f"wrote      {rec}  (rerun {rec})")
    moved = sum(r.failed for r in rows)
    lines.append(
        f"result     {'nothing moved beyond its tolerance' if ok else f'{moved} moved beyond the tolerance (WORSE / now fails)'}"
    )
    if not args.quiet:
        print("\n".join(lines))
    return EXIT_OK if ok else EXIT_FAIL
