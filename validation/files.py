"""The files of the commands: reading what users hand them, with one-line errors, and checking
where they will write before any work is done."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tomllib
import unicodedata
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from psoba.errors import InputError, require_toml_integers


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file as a dict, or an InputError naming the file and the fix."""
    file = str(path)
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{what} not found: {file}; give an existing .toml file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{file}: cannot be read ({exc}); give a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{file}: not valid TOML ({exc}); fix the syntax") from None
    require_toml_integers(data, file)
    return data


def read_json(
    path: str | Path, what: str, written_by: str, keys: tuple[str, ...], newest_format: int
) -> dict[str, Any]:
    """A JSON document written by this project (checked for its keys and format), or an InputError."""
    file = str(path)
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{what} not found: {file}; give a file written by {written_by}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(
            f"{file}: not a readable {what} ({exc}); give a file written by {written_by}"
        ) from None
    if not isinstance(doc, dict) or any(k not in doc for k in keys):
        raise InputError(
            f"{file}: not a {what} (it lacks {', '.join(repr(k) for k in keys)}); give a file written by {written_by}"
        )
    if not isinstance(doc["format"], int) or doc["format"] > newest_format:
        raise InputError(
            f"{file}: {what} format {doc['format']!r} is newer than this version reads ({newest_format}); upgrade, or regenerate it"
        )
    return doc


# ------------------------------------------------------------------ outputs
NAME_RULE = "letters, digits, '-' and '_'"
STAGE_PREFIX = ".validate-"
_STAGE = re.compile(r"\.validate-([1-9][0-9]{0,9})")


def check_name(name: str, what: str, fix: str) -> None:
    """Raise InputError unless ``name`` can name output files: one or more letters, digits,
    '-' and '_' (so no '.', '..', separators, spaces, newlines or other control characters)."""
    ok = bool(name) and all(
        ch in "-_" or unicodedata.category(ch)[0] == "L" or unicodedata.category(ch) == "Nd"
        for ch in name
    )
    if not ok:
        raise InputError(
            f"{what} {name!r} cannot name output files: a name holds only {NAME_RULE}; {fix}"
        )


def _limits(existing: Path) -> tuple[int, int]:
    """The file system's NAME_MAX and PATH_MAX (bytes) where ``existing`` lies."""
    limits = []
    for key, default in (("PC_NAME_MAX", 255), ("PC_PATH_MAX", 4096)):
        try:
            limits.append(int(os.pathconf(existing, key)))
        except (OSError, ValueError, AttributeError):
            limits.append(default)
    return limits[0], limits[1]


def _existing_ancestor(path: Path) -> Path:
    """The nearest folder (or file) on the way up from ``path`` that exists."""
    p = Path(os.path.abspath(path))
    while p != p.parent:
        try:
            if p.exists():
                break
        except OSError:  # a name too long to look at: it does not exist
            pass
        p = p.parent
    return p


def _plain_path(path: Path, flag: str) -> str:
    text = str(path)
    if any(unicodedata.category(ch) == "Cc" for ch in text):
        raise InputError(
            f"{flag} {text!r}: a path may not hold control characters (newline, tab, …); "
            f"give another {flag}"
        )
    return text


def _creatable_folder(folder: Path, flag: str, given: str) -> None:
    """Raise InputError unless ``folder`` is a writable folder, or one that can be made."""
    why = ""
    if folder.exists():
        if not folder.is_dir():
            why = f"{folder} is a file, not a folder"
        elif not os.access(folder, os.W_OK | os.X_OK):
            why = f"the folder {folder} does not let this user write in it"
    else:
        anc = _existing_ancestor(folder)
        if not anc.is_dir():
            why = f"{anc} is a file, so the folder {folder} cannot be made"
        elif not os.access(anc, os.W_OK | os.X_OK):
            why = f"{folder} cannot be made in {anc}, which this user cannot write in"
    if why:
        raise InputError(f"{flag} {given} is not writable: {why}; give another {flag}")


def _fits(paths: list[Path], flag: str, given: str) -> None:
    """Raise InputError unless every path fits the file system's limits on names and paths."""
    for p in paths:
        name_max, path_max = _limits(_existing_ancestor(p.parent))
        for part in p.parts:
            n = len(os.fsencode(part))
            if n > name_max:
                raise InputError(
                    f"{flag} {given}: the name {part[:24]!r}… is {n} bytes, more than the "
                    f"file system allows ({name_max}); give shorter names"
                )
        n = len(os.fsencode(os.path.abspath(p)))
        if n >= path_max:
            raise InputError(
                f"{flag} {given}: {p.name} would have a path of {n} bytes, more than the file "
                f"system allows ({path_max - 1}); give a shorter {flag}"
            )


@contextlib.contextmanager
def _unexpected(flag: str, given: str) -> Iterator[None]:
    """An OSError while looking at a path (a folder that cannot be searched) as an InputError."""
    try:
        yield
    except OSError as exc:
        raise InputError(
            f"{flag} {given}: cannot be looked at ({exc.strerror or exc}); give another {flag}"
        ) from None


def check_output_folder(
    folder: Path, names: Sequence[str], temporary: Sequence[str] = (), flag: str = "--out"
) -> None:
    """Raise InputError unless the files ``names`` (and the ``temporary`` paths, relative to
    ``folder``, written on the way) can be written in ``folder``: every path fits the file
    system's limits, the folder is writable or can be made, no ``name`` in it is a folder."""
    given = _plain_path(folder, flag)
    with _unexpected(flag, given):
        _fits([folder / n for n in (*names, *temporary)], flag, given)
        _creatable_folder(folder, flag, given)
        for name in names:
            if (folder / name).is_dir():
                raise InputError(
                    f"{flag} {given}: {folder / name} is a folder where the command writes its "
                    f"{name}; remove it or give another {flag}"
                )


def check_output_file(
    path: Path, flag: str, taken: dict[Path, str] | None = None, example: str = "junit.xml"
) -> None:
    """Raise InputError unless the file ``path`` can be written (under a temporary name beside
    it first): within the file system's limits, not a folder, its folder writable or possible
    to make, and not one of the command's other outputs (``taken``: path → what it is).
    ``example`` names a file of the kind in the message for a folder."""
    given = _plain_path(path, flag)
    with _unexpected(flag, given):
        _fits([path, path.with_name(f".{path.name}.{os.getpid()}.part")], flag, given)
        if os.path.basename(given) in ("", ".", "..") or path.is_dir():
            raise InputError(
                f"{flag} {given} is a folder; give the path of a file, like {path / example}"
            )
        _creatable_folder(path.parent, flag, given)
        for other, what in (taken or {}).items():
            if path.resolve() == other.resolve():
                raise InputError(
                    f"{flag} {given} is where the command writes {what}; give another file"
                )


RECORDING_MAGIC = b"RRF2"  # how a Rerun recording (.rrd) begins


def check_recording_file(path: Path, flag: str, example: str) -> None:
    """Raise InputError unless ``path`` can be written as a Rerun recording: as
    :func:`check_output_file`, named ``*.rrd``, and not an existing file that is not one (it
    would be overwritten)."""
    check_output_file(path, flag, example=example)
    if path.suffix.lower() != ".rrd":
        raise InputError(
            f"{flag} {path}: a recording is written there; give a file name ending in .rrd, "
            f"like {path.with_name(example)}"
        )
    with _unexpected(flag, str(path)):
        if path.is_file() and path.stat().st_size:
            with open(path, "rb") as f:
                head = f.read(len(RECORDING_MAGIC))
            if head != RECORDING_MAGIC:
                raise InputError(
                    f"{flag} {path} exists and is not a Rerun recording; it is not overwritten: "
                    "remove it or give another file"
                )


def stage_name() -> str:
    """This process's staging folder's name: ``.validate-<pid>``."""
    return f"{STAGE_PREFIX}{os.getpid()}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    except OverflowError:  # no process has such a number
        return False
    return True


def stale_stages(out: Path) -> list[Path]:
    """Staging folders in ``out`` left by processes that are gone (killed before they could
    clean up): folders named exactly ``.validate-<pid>`` whose process does not exist."""
    try:
        entries = list(out.iterdir())
    except OSError:
        return []
    stale = []
    for p in entries:
        m = _STAGE.fullmatch(p.name)
        if m and p.is_dir() and not p.is_symlink():
            pid = int(m.group(1))
            if pid != os.getpid() and not _alive(pid):
                stale.append(p)
    return stale


def staging(out: Path) -> Path:
    """A hidden staging folder ``out/.validate-<pid>`` (created empty, checked writable); stale
    staging folders of processes that are gone are removed on the way. Interrupted on the way
    (a signal), it removes the folder it made: the caller never got its name to remove it."""
    stage = out / stage_name()
    made = False
    try:
        out.mkdir(parents=True, exist_ok=True)
        for old in stale_stages(out):
            shutil.rmtree(old, ignore_errors=True)
        if stage.exists():  # a process of the same number that is gone left it
            shutil.rmtree(stage)
        made = True
        stage.mkdir()
        (stage / ".probe").write_text("")
        (stage / ".probe").unlink()
    except OSError as exc:
        if made:
            shutil.rmtree(stage, ignore_errors=True)
        raise InputError(
            f"output folder {out} is not writable ({exc.strerror}); give another --out"
        ) from None
    except BaseException:  # Ctrl-C, SIGTERM, SIGHUP (validation.process)
        if made:
            shutil.rmtree(stage, ignore_errors=True)
        raise
    return stage
