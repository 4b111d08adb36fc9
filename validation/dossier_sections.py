"""The dossier's parts: values for people, tables, and each section's HTML from the report
(a dict) and the run's flight.npz (:class:`validation.dossier_data.FlightData`, or None)."""

from __future__ import annotations

import math
from html import escape

from . import dossier_figures as figs
from .dossier_data import FLIGHT_FILE, FlightData
from .weather_text import turbulence_category


# ------------------------------------------------------------------ small pieces
def num(v, unit: str = "", digits: int = 3) -> str:
    """A value for people: numbers to ``digits`` significant figures, None as a dash."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        text = str(v)
    elif isinstance(v, float):
        if not math.isfinite(v):
            return "—"
        text = f"{v:.{digits}g}" if abs(v) < 10**digits else f"{v:.0f}"
    else:
        return escape(str(v))
    return f"{text} {escape(unit)}".strip()


def _table(rows, head=None, cls="kv") -> str:
    """A table: ``kv`` (a heading cell, then values) or ``grid`` (a header row; on a narrow
    screen each row becomes a card whose cells carry their column's name, ``data-label``).
    A row may start with a dict of the ``<tr>``'s attributes."""
    out = [f'<div class="scroll"><table class="{cls}">']
    labels = [escape(h) for h in head or []]
    if head:
        out.append('<tr class="head">' + "".join(f"<th>{h}</th>" for h in labels) + "</tr>")
    for r in rows:
        attrs = ""
        if isinstance(r[0], dict):
            attrs = " " + " ".join(f'{k}="{escape(v)}"' for k, v in r[0].items())
            r = r[1:]
        if cls == "kv":
            cells = f"<th>{r[0]}</th>" + "".join(f"<td>{c}</td>" for c in r[1:])
        else:
            cells = "".join(
                f'<td data-label="{labels[i]}">{c}</td>' if i < len(labels) else f"<td>{c}</td>"
                for i, c in enumerate(r)
            )
        out.append(f"<tr{attrs}>{cells}</tr>")
    out.append("</table></div>")
    return "\n".join(out)


def figure(fig, alt: str) -> str:
    if fig is None:
        return ""
    uri, caption = fig
    return f'<figure><img src="{uri}" alt="{escape(alt)}"><figcaption>{escape(caption)}</figcaption></figure>'


def section(n: int, title: str, body: str) -> str:
    return f'<section><h2><span class="no">{n}</span>{escape(title)}</h2>\n{body}\n</section>'


def _mono(text) -> str:
    return f'<span class="mono">{escape(str(text))}</span>' if text else "not recorded"


def wind_words(w: dict | None) -> str:
    if not w:
        return "not recorded"
    e, n, _ = (list(w.get("steady_mps") or [0, 0, 0]) + [0, 0, 0])[:3]
    speed = math.hypot(e, n)
    parts = []
    if speed > 0:
        frm = (math.degrees(math.atan2(-e, -n)) + 360) % 360
        parts.append(f"{speed:.1f} m/s from {frm:.0f}° (at 10 m above ground)")
    if w.get("turbulence"):
        w20 = w.get("turbulence_wind_mps", 0)
        parts.append(
            f"turbulence {turbulence_category(w20)} (W20 {w20:g} m/s at 20 ft, σ_w "
            f"{0.1 * w20:.2g} m/s; severity {w['turbulence']} only turns it on)"
        )
    if w.get("gusts"):
        parts.append(
            f"{len(w['gusts'])} gust(s) up to {max(g['magnitude_mps'] for g in w['gusts']):g} m/s"
        )
    return "; ".join(parts) or "calm"


def words(v) -> str:
    """Nested values for people: ``k: v; k: v``, lists joined by commas."""
    if isinstance(v, dict):
        return "; ".join(f"{k}: {words(x)}" for k, x in v.items()) or "—"
    if isinstance(v, list | tuple):
        return ", ".join(words(x) for x in v) or "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return "—" if v is None else str(v)


def _place(fd: FlightData | None, xyz) -> str:
    if fd is None or xyz is None:
        return "—"
    ll = fd.lonlat([xyz[:2]])
    return "—" if ll is None else f"{ll[0][1]:.6f}, {ll[0][0]:.6f}"


def _xyz(p) -> str:
    return "—" if p is None else "(" + ", ".join(f"{v:.1f}" for v in p) + ")"


# ------------------------------------------------------------------ sections
def determination(r: dict) -> str:
    ok = r.get("verdict") == "flyable"
    failed = [c for c in r.get("checks") or [] if not c.get("passed")]
    gates = [g for g in r.get("gates") or [] if not g.get("passed")]
    if ok and not gates:
        words = f"All {len(r.get('checks') or [])} checks passed. The route is judged flyable."
    else:
        names = ", ".join(c["name"] for c in failed + gates)
        words = f"{len(failed)} check(s) and {len(gates)} gate(s) failed: {escape(names)}."
    fl = r.get("flight")
    if fl is None:
        words += " The plan was not flown."
    elif fl.get("cause"):
        words += f" The flight ended early: {escape(fl['cause'])}."
    label = "FLYABLE" if ok else "NOT FLYABLE"
    return (f'<div class="verdict {"pass" if ok else "fail"}"><div class="stamp">{label}</div>'
            f"<p>{words}</p></div>")  # fmt: skip


def mission(r: dict, fd: FlightData | None) -> str:
    sc, veh, pl, fl = (
        r.get("scene") or {},
        r.get("vehicle") or {},
        r.get("plan") or {},
        r.get("flight"),
    )
    sensors = r.get("sensors") or {}
    weather = r.get("weather") or {}
    rows = [
        ("Scene", f"{escape(sc.get('name', '?'))} — {_mono(sc.get('path'))}"),
        ("Terrain", f"{escape(str(sc.get('terrain', '—')))}, {num((sc.get('extent_m') or [None])[0], 'm')} × {num((sc.get('extent_m') or [None, None])[1], 'm')}"),
        ("Start", f"{_xyz(sc.get('start_m'))} m; lat, lon {_place(fd, sc.get('start_m'))}"),
        ("Goal", f"{_xyz(sc.get('goal_m'))} m; lat, lon {_place(fd, sc.get('goal_m'))}"),
        ("Airspace", f"minimum clearance {num(sc.get('min_clearance_m'), 'm')}, ceiling {num(sc.get('ceiling_agl_m'), 'm above ground')}"),
        ("Vehicle", f"{escape(str(veh.get('model', '—')))}, {num(veh.get('mass_kg'), 'kg')} with {num(veh.get('payload_kg'), 'kg')} payload; pack {escape(str((veh.get('pack') or {}).get('name', '—')))}, charge at take-off {num(veh.get('battery_soc'))}"),
        ("Navigation sensors", escape(str(sensors.get("name", "not recorded (flown on the true state)")))),
        ("Weather", escape(wind_words(r.get("wind"))) + (f"; air temperature {num(weather.get('temperature_c'), '°C')}" if weather.get("temperature_c") is not None else "")),
        ("Planner", f"{escape(str(r.get('algorithm', '—')))}, seed {num(r.get('seed'))}, population {num(pl.get('population'))}, {num(pl.get('iterations'))} iterations, {num(pl.get('nodes'))} nodes"),
        ("Plan", f"{num(pl.get('length_m'), 'm')} long, cost {num(pl.get('cost'), digits=4)}, {'feasible' if pl.get('feasible') else 'NOT feasible'}: {escape(str(pl.get('message', '')))}"),
    ]  # fmt: skip
    if fl is None:
        why = next(
            (c.get("detail") for c in r.get("checks") or [] if c.get("id") == "plan_feasible"), None
        )
        rows.append(
            (
                "Flight",
                f"<b>No flight.</b> The plan was not flown because it is not feasible: {escape(str(why or pl.get('message', 'no reason recorded')))}",
            )
        )
    else:
        rows.append(
            (
                "Flight",
                f"{escape(str(fl.get('exit_status')))}: {escape(str(fl.get('message', '')))}; {num(fl.get('duration_s'), 's')} simulated, goal {'reached' if fl.get('reached_goal') else 'NOT reached'}",
            )
        )
    return _table([(k, v) for k, v in rows])


def checks(r: dict, fd: FlightData | None) -> str:
    rows = []
    for i, c in enumerate(r.get("checks") or [], 1):
        op = "≥" if c.get("kind") == "min" else "≤"
        res = (
            "pass"
            if c.get("passed")
            else (
                "FAIL (cut short)"
                if (c.get("extra") or {}).get("cut_short_at_s") is not None
                else "FAIL"
            )
        )
        rows.append((
            {"class": "ok" if c.get("passed") else "bad"}, str(i), escape(c.get("name", c.get("id", "?"))),
            f"<b>{res}</b>", num(c.get("value"), c.get("unit", ""), 4), f"{op} {num(c.get('limit'), c.get('unit', ''), 4)}",
            _xyz(c.get("where")), _place(fd, c.get("where")),
            num(c.get("when"), "s"), escape(c.get("detail") or ""),
        ))  # fmt: skip
    head = [
        "No.",
        "check",
        "result",
        "value",
        "limit",
        "where (x, y, z m)",
        "lat, lon",
        "when",
        "detail",
    ]
    out = _table(rows, head, cls="grid")
    gates = r.get("gates") or []
    if gates:
        grows = [({"class": "ok" if g.get("passed") else "bad"}, escape(g.get("name", "")),
                  "pass" if g.get("passed") else "<b>FAIL</b>", num(g.get("value")),
                  f"{'≥' if g.get('kind') == 'min' else '≤'} {num(g.get('limit'))}", escape(g.get("detail") or ""))
                 for g in gates]  # fmt: skip
        out += "<h3>Gates and baseline</h3>" + _table(
            grows, ["gate", "result", "value", "limit", "detail"], cls="grid"
        )
    return out


def robustness(r: dict) -> str:
    rob = r.get("robustness")
    if not rob:
        return '<p>No dispersed flights were run for this record (<span class="mono">validate --dispersions N</span> flies N flights under drawn conditions and gives the probability of a flyable flight with its interval).</p>'
    lo, hi = (list(rob.get("ci95") or [None, None]) + [None, None])[:2]
    rows = [
        ("Flights", f"{num(rob.get('n'))} dispersed flights, {num(rob.get('flyable'))} flyable"),
        ("Probability of a flyable flight", f"<b>{num(rob.get('flyable_probability'))}</b>, 95 % interval [{num(lo)}, {num(hi)}] ({escape(str(rob.get('ci_method', '')))})"),
        ("What was drawn", escape(words(rob.get("distributions")))),
        ("Failures by check", escape(", ".join(f"{k}: {v}" for k, v in (rob.get("failures") or {}).items())) or "none"),
    ]  # fmt: skip
    worst = rob.get("worst")
    if worst:
        rows.append(
            (
                "Worst flight",
                f"no. {num(worst.get('index'))}, seed {num(worst.get('seed'))}: {escape(str(worst.get('verdict', '')))}; failed {escape(', '.join(worst.get('failed') or [])) or 'nothing'}; conditions {escape(words(worst.get('conditions')))}",
            )
        )
    out = _table(rows)
    metrics = sorted(set().union(*(set(rob.get(p) or {}) for p in ("p50", "p95", "p99"))))
    if metrics:
        prow = [
            (m,) + tuple(num((rob.get(p) or {}).get(m)) for p in ("p50", "p95", "p99"))
            for m in metrics
        ]
        out += "<h3>Percentiles over the dispersed flights</h3>" + _table(
            prow, ["metric", "p50", "p95", "p99"], cls="grid"
        )
    return out + figure(figs.dispersion_figure(r), "dispersed flights")


def battery_wind(r: dict, fd: FlightData | None) -> str:
    fl = r.get("flight") or {}
    lim = r.get("limits") or {}
    mean = fl.get("mean_wind_mps")
    sust = next((c.get("value") for c in r.get("checks") or [] if c.get("id") == "mean_wind"), None)
    whole = (
        f"{num(math.hypot(mean[0], mean[1]), 'm/s')} horizontal over the flight" if mean else "—"
    )
    rows = [
        ("Energy drawn", num(fl.get("energy_used_Wh"), "Wh")),
        ("Charge left at landing", f"{num(fl.get('battery_remaining_frac'))} (reserve required {num(lim.get('min_battery_reserve_frac'))})"),
        ("Lowest voltage", num(fl.get("min_battery_voltage_V"), "V")),
        ("Wind set", escape(wind_words(r.get("wind")))),
        ("Sustained wind met", f"{num(sust, 'm/s')}, its largest 1-minute mean (vehicle limit {num(lim.get('max_wind_mps'), 'm/s')})"),
        ("Mean wind met", whole),
    ]  # fmt: skip
    t = (r.get("weather") or {}).get("temperature_c")
    if t is not None:
        rows.append(("Air temperature", num(t, "°C")))
    return _table(rows) + (
        figure(figs.battery_wind_figure(r, fd), "battery and wind") if fd else ""
    )


def navigation(r: dict, fd: FlightData | None) -> str:
    sensors, nav = r.get("sensors"), (r.get("flight") or {}).get("navigation")
    if not sensors and not nav:
        return "<p>The flight was flown on the true state (no sensor model recorded).</p>"
    rows = [(escape(str(k)), escape(words(v)) if isinstance(v, dict | list) else num(v))
            for k, v in (sensors or {}).items()]  # fmt: skip
    out = "<h3>Sensor profile</h3>" + _table(rows) if rows else ""
    if nav:
        out += "<h3>Navigation error</h3>" + _table(
            [
                (escape(k), num(v) if not isinstance(v, list) else escape(str(v)))
                for k, v in nav.items()
            ]
        )
    return out + (figure(figs.navigation_figure(fd), "navigation error") if fd else "")


def provenance(r: dict, report_sha: str, fd: FlightData | None, fd_sha: str | None) -> str:
    p = r.get("provenance") or {}
    if not p:
        note = "<p>This report was written before provenance was kept: the hashes, seeds and command below are what the report has.</p>"
    else:
        note = ""
    seeds = p.get("seeds") or {"planner": r.get("seed")}
    rows = [
        ("Command", _mono(p.get("command"))),
        ("Working folder", _mono(p.get("cwd"))),
        ("Run at (UTC)", escape(str(p.get("created_utc", "not recorded")))),
        ("Scene file", f"{_mono(p.get('scene_file') or (r.get('scene') or {}).get('path'))}<br>SHA-256 {_mono(p.get('scene_sha256'))}"),
        ("DEM", f"{escape(str(p.get('dem') or 'none (synthetic terrain)'))}" + (f" — {_mono(p.get('dem_file'))}<br>SHA-256 {_mono(p.get('dem_sha256'))}" if p.get("dem") else "")),
    ]  # fmt: skip
    for name, sha in (p.get("inputs_sha256") or {}).items():
        rows.append((f"Input {escape(name)}", f"SHA-256 {_mono(sha)}"))
    rows += [
        ("Seeds", escape(", ".join(f"{k} {v}" for k, v in seeds.items()))),
        ("report.json", f"SHA-256 {_mono(report_sha)}"),
        (FLIGHT_FILE, f"SHA-256 {_mono(fd_sha)}" if fd_sha else "not in the run folder"),
        ("Versions", escape(", ".join(f"{k} {v}" for k, v in (r.get("versions") or {}).items()))),
    ]
    gains = p.get("gains") or {}
    if gains:
        rows.append(("Controller gains", escape(", ".join(f"{k} {v:g}" for k, v in gains.items()))))
    return note + _table(rows)
