"""Reading the files users hand to the commands, with one-line errors."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

from psoba.errors import InputError


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file as a dict, or an InputError naming the file and the fix."""
    file = str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{what} not found: {file}; give an existing .toml file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{file}: cannot be read ({exc}); give a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{file}: not valid TOML ({exc}); fix the syntax") from None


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
