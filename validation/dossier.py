"""The validation dossier: one self-contained HTML file a person can read, print and file.

    validate --scene real_dem --dossier            # writes DIR/dossier.html beside report.json
    validate dossier runs/real_dem-psoba-1/report.json [--out FILE]   # again, from an old run

Everything it shows comes from ``report.json`` and, for the map and the profiles, the
``flight.npz`` the run folder keeps beside it (:mod:`validation.dossier_data`); without that
file the dossier says what it cannot show and gives the rest. No network: no scripts, no
links to fetch, the figures embedded as PNG ``data:`` URIs (:mod:`validation.dossier_figures`).
Sections: the determination, the mission, the map, the height profile, every check and gate
(value, limit, where and when), the dispersions and their interval, the battery and the wind,
the navigation, and the provenance that makes the run reproducible. ``docs/design.md``,
"The dossier".
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from html import escape
from pathlib import Path

from psoba.errors import InputError

from . import dossier_figures as figs
from .dossier_data import FLIGHT_FILE, FlightData, read_flight_data
from .dossier_sections import (
    battery_wind,
    checks,
    determination,
    figure,
    mission,
    navigation,
    num,
    provenance,
    robustness,
    section,
)
from .dossier_style import CSS

DOSSIER_FILE = "dossier.html"


def render(
    report: dict,
    fd: FlightData | None,
    report_sha: str,
    fd_sha: str | None = None,
    unused: str = "",
) -> str:
    """The dossier's HTML for a report and its run's flight.npz (None: not there, or, with
    ``unused`` saying why, there but not this run's flight)."""
    r = report
    sc = r.get("scene") or {}
    record = f"{sc.get('name', '?')}-{r.get('algorithm', '?')}-{r.get('seed', '?')}"
    created = (r.get("provenance") or {}).get("created_utc", "not recorded")
    parts = [f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>Validation dossier {escape(record)}</title>
<style>{CSS}</style></head><body><main class="page">
<header><div class="org">UAS flight validation · psoba-flight</div>
<h1>Validation dossier</h1><div class="sub">Police drone route: planned, flown in simulation and checked</div>
<table class="meta"><tr><th>Record</th><td class="mono">{escape(record)}</td><th>Run at (UTC)</th><td>{escape(str(created))}</td></tr>
<tr><th>Report</th><td class="mono">{escape(report_sha[:16])}…</td><th>Exit code</th><td>{num(r.get("exit_code"))}</td></tr></table>
</header>""", determination(r)]  # fmt: skip
    n = 1
    parts.append(section(n, "Mission", mission(r, fd)))
    n += 1
    if fd is None:
        parts.append(
            section(
                n,
                "Map and profile",
                f'<p class="note">{escape(unused) if unused else f"The run folder holds no {FLIGHT_FILE} (a run written before it was kept, or the report copied alone)"}: the map, the height profile and the time series cannot be drawn. Everything else in this dossier comes from report.json.</p>',
            )
        )
    else:
        parts.append(section(n, "Mission map", figure(figs.map_figure(r, fd), "mission map")))
        n += 1
        parts.append(
            section(
                n,
                "Height above ground along the route",
                figure(figs.profile_figure(r, fd), "height profile"),
            )
        )
    sections = (("Checks", checks(r, fd)), ("Dispersions", robustness(r)),
                ("Battery and wind", battery_wind(r, fd) if r.get("flight") else "<p>No flight: nothing was drawn from the pack.</p>"),
                ("Navigation", navigation(r, fd)), ("Provenance and reproduction", provenance(r, report_sha, fd, fd_sha)))  # fmt: skip
    for title, body in sections:
        n += 1
        parts.append(section(n, title, body))
    parts.append("""<section class="sign"><h2>Review</h2><table class="signature">
<tr><th>Reviewed by</th><td></td><th>Badge / ID</th><td></td></tr>
<tr><th>Date</th><td></td><th>Signature</th><td></td></tr></table>
<p class="foot">Made by <span class="mono">validate dossier</span> from report.json and flight.npz; every figure is embedded in this file and nothing is fetched from elsewhere. The command above, run with the same versions, gives the same plan and the same flight.</p></section>
</main></body></html>""")  # fmt: skip
    return "\n".join(parts) + "\n"


# ------------------------------------------------------------------ files
def run_id(report: dict) -> str:
    """``<scene>-<algorithm>-<seed>``: the run a report (and its flight.npz) is of."""
    return (
        f"{(report.get('scene') or {}).get('name')}-{report.get('algorithm')}-{report.get('seed')}"
    )


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _write(path: Path, html: str) -> Path:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_text(html, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def flight_for(report: dict, flight_file: Path | None) -> tuple[FlightData | None, str]:
    """The run's flight from ``flight_file`` (None: none beside the report), and, when a file
    is there but is not this run's flight, why (for the dossier's note)."""
    fd = read_flight_data(flight_file) if flight_file is not None else None
    if flight_file is not None and fd is None:
        return None, (
            f"The run folder's {FLIGHT_FILE} cannot be read as one "
            "(damaged, overwritten, or of a newer version)"
        )
    if fd is not None and str(fd.get("run")) != run_id(report):  # another run's: not this one's
        return None, f"The run folder's {FLIGHT_FILE} is another run's, not this report's"
    return fd, ""


def write_dossier(path: Path, report: dict, report_sha: str, flight_file: Path | None) -> Path:
    """Render the dossier of ``report`` (with ``flight_file`` when there is one) to ``path``."""
    fd, unused = flight_for(report, flight_file)
    fd_sha = hashlib.sha256(flight_file.read_bytes()).hexdigest() if fd is not None else None
    return _write(Path(path), render(report, fd, report_sha, fd_sha, unused))


def run_files(stage: Path, outcome, report: dict, dossier: bool) -> list[Path]:
    """The run's flight.npz and, with ``dossier``, its dossier.html, written into ``stage``;
    the report's hash is that of the report.json ``validate`` writes next."""
    from .dossier_data import write_flight_data

    out = [write_flight_data(stage / FLIGHT_FILE, outcome)]
    if dossier:
        text = json.dumps(report, indent=2, allow_nan=False) + "\n"
        out.append(write_dossier(stage / DOSSIER_FILE, report, sha256_text(text), out[0]))
    return out


def dossier_main(argv: list[str]) -> int:
    """``validate dossier REPORT.json [--out FILE]``: 0 written, 2 bad input."""
    from .cli import Parser
    from .files import check_output_file, read_json
    from .pipeline import REPORT_FORMAT

    p = Parser(
        prog="validate dossier",
        description="Render the validation dossier of a run again from its report.json.",
    )
    p.add_argument(
        "report",
        metavar="REPORT.json",
        help="a report.json written by validate (its flight.npz beside it is used)",
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        help=f"where to write it (default: {DOSSIER_FILE} beside the report)",
    )
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)  # fmt: skip
    src = Path(args.report)
    if src.is_dir():
        src = src / "report.json"
    report = read_json(
        src, "report", "validate (its report.json)", ("format", "scene", "checks"), REPORT_FORMAT
    )
    out = Path(args.out) if args.out else src.parent / DOSSIER_FILE
    if out.resolve() == src.resolve():
        raise InputError(f"--out {out} is the report itself; give another file for the dossier")
    if out.suffix.lower() not in (".html", ".htm"):  # never the run's flight.npz or recording
        raise InputError(
            f"--out {out}: a dossier is an HTML page; give a file name ending in .html"
        )
    check_output_file(out, "--out")
    out.parent.mkdir(parents=True, exist_ok=True)
    npz = src.parent / FLIGHT_FILE
    try:
        write_dossier(
            out, report, hashlib.sha256(src.read_bytes()).hexdigest(), npz if npz.exists() else None
        )
    except OSError as exc:
        raise InputError(
            f"the dossier could not be written ({exc.strerror or exc}: {out}); give another --out"
        ) from None
    if not args.quiet:
        fd, unused = flight_for(report, npz if npz.exists() else None)
        note = f"  (no {FLIGHT_FILE} beside the report: no map or profiles)"
        if unused:
            note = f"  ({unused[0].lower()}{unused[1:]}: no map or profiles)"
        print(f"dossier    {out}" + ("" if fd is not None else note), file=sys.stdout)
    return 0
