"""The report's ``provenance``: what makes a run reproducible (``docs/design.md``, "Provenance").

    provenance(outcome)  ->  {"created_utc", "scene_file", "scene_sha256", "dem", "dem_file",
                              "dem_sha256", "inputs_sha256", "gains", "seeds", "argv",
                              "command", "cwd"}

The scene file is hashed as it lies on disk (the bytes ``load_scene`` read), the DEM it names
(``builtin:jacksboro`` is matplotlib's sample file) and the GIS files of its ``[[buildings]]``
and ``[[no_fly]]`` entries likewise (a Shapefile with its sidecars). A scene made in code has no
file: its hashes are ``null``. ``argv`` is the command line of the process; ``validate`` puts the
arguments it was given there (:func:`command_line`).
"""

from __future__ import annotations

import hashlib
import os
import shlex
import sys
import tomllib
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

_HASHES: dict[tuple[str, int, int], str] = {}  # (path, size, mtime_ns) → sha256
SIDECARS = (".shx", ".dbf", ".prj", ".cpg")  # a Shapefile's other files


def sha256_file(path: str | Path) -> str | None:
    """The SHA-256 of a file (hex), or None when it cannot be read; cached by size and mtime."""
    try:
        st = os.stat(path)
        key = (str(path), st.st_size, st.st_mtime_ns)
        if key not in _HASHES:
            h = hashlib.sha256()
            with open(path, "rb") as f:
                for block in iter(lambda: f.read(1 << 20), b""):
                    h.update(block)
            _HASHES[key] = h.hexdigest()
        return _HASHES[key]
    except OSError:
        return None


def _builtin_dem(spec: str) -> Path | None:
    if spec != "builtin:jacksboro":
        return None
    from psoba.dem_formats import sample_dem_path

    try:
        return sample_dem_path()
    except AttributeError:  # matplotlib is not installed
        return None


def _scene_inputs(path: Path) -> tuple[dict[str, Any], dict[str, str | None]]:
    """The DEM (spec, file, sha256) and the GIS files' hashes a scene file names."""
    dem: dict[str, Any] = {"dem": None, "dem_file": None, "dem_sha256": None}
    files: dict[str, str | None] = {}
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return dem, files
    spec = (data.get("terrain") or {}).get("dem")
    if isinstance(spec, str):
        builtin = _builtin_dem(spec)
        file = builtin if builtin is not None else path.parent / spec
        dem = {
            "dem": spec,
            "dem_file": "matplotlib sample_data/jacksboro_fault_dem.npz" if builtin else spec,
            "dem_sha256": sha256_file(file),
        }
    for table in ("buildings", "no_fly"):
        for entry in data.get(table) or []:
            name = entry.get("file") if isinstance(entry, dict) else None
            if not isinstance(name, str):
                continue
            f = path.parent / name
            files[name] = sha256_file(f)
            if f.suffix.lower() == ".shp":
                for ext in SIDECARS:
                    side = f.with_suffix(ext)
                    if side.exists():
                        files[str(Path(name).with_suffix(ext))] = sha256_file(side)
    return dem, files


def input_files(scene, *others) -> dict[Path, str]:
    """The files a run reads, each with what it is: the scene file, its DEM and GIS files (a
    shapefile with its sidecars) and ``others`` ((path or None, what) pairs: the gates file, the
    baseline): what no output may overwrite."""
    out: dict[Path, str] = {}
    path = Path(scene.path) if getattr(scene, "path", None) else None
    if path is not None:
        out[path] = "the scene file"
        dem, files = _scene_inputs(path)
        if dem.get("dem") and _builtin_dem(dem["dem"]) is None:
            out[path.parent / dem["dem"]] = "the scene's DEM"
        for name in files:
            out[path.parent / name] = "a GIS file of the scene"
    for given, what in others:
        if given:
            out[Path(given)] = what
    return out


def command_line(argv: list[str] | None = None) -> dict[str, Any]:
    """``argv`` (the arguments after ``validate``; default: this process's), the command as one
    shell line, and the folder it ran in (relative paths in it are relative to that)."""
    args = list(sys.argv[1:] if argv is None else argv)
    return {"argv": args, "command": shlex.join(["validate", *args]), "cwd": os.getcwd()}


def provenance(o) -> dict[str, Any]:
    """The provenance block of an outcome's report (the module docstring)."""
    from .pipeline import _scene_path

    sc = o.scene
    path = Path(sc.path) if sc.path else None
    dem, files = _scene_inputs(path) if path is not None else ({}, {})
    load = o.vehicle
    sensor_seed = getattr(o, "sensor_seed", None)
    attempts = getattr(o, "attempts", None) or ()
    chosen = next((a.entry for a in attempts if a.entry.get("chosen")), None)
    return {
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "scene_file": _scene_path(sc) or None,
        "scene_sha256": sha256_file(path) if path is not None else None,
        "dem": dem.get("dem"),
        "dem_file": dem.get("dem_file"),
        "dem_sha256": dem.get("dem_sha256"),
        "inputs_sha256": files,
        "gains": asdict(load.spec.gains) if load is not None else None,
        "seeds": {
            # the plan reported: a replan's is drawn with its attempt's seed from a warm start
            "planner": chosen["seed"] if chosen else o.seed,
            "planner_attempt": chosen["index"] if chosen else 0,
            "turbulence": o.seed,
            "sensors": o.seed if sensor_seed is None else sensor_seed,
        },
        **command_line(),
    }
