"""Writing and reading files safely, for every stage: atomic writes, JSON, checksums.

A file is written to a temporary file in the same folder and renamed over its name, so that a reader (or a
run that is stopped part way) never sees half of it.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from signnav.errors import SignnavError


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder, flushed, then renamed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(descriptor, "wb") as file:
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def write_json(path: str | os.PathLike[str], data: Any, indent: int | None = 1) -> Path:
    """``data`` as JSON with sorted keys (the same data gives the same bytes), written atomically."""
    separators = None if indent is not None else (",", ":")
    text = json.dumps(data, indent=indent, sort_keys=True, separators=separators)
    return atomic_write_bytes(path, (text + "\n").encode())


def read_json(path: str | os.PathLike[str], what: str = "JSON file") -> Any:
    """The JSON in ``path``; SignnavError naming the file and ``what`` it should be when it is missing,
    unreadable or not JSON."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SignnavError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise SignnavError(f"{path}: is a folder, not a {what}") from None
    except OSError as error:
        raise SignnavError(f"{path}: cannot read the {what} ({error.strerror})") from None
    try:
        return json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise SignnavError(f"{path}: corrupt {what} (not valid JSON: {first})") from None


def read_json_object(path: str | os.PathLike[str], what: str = "JSON file") -> dict[str, Any]:
    """:func:`read_json`, and SignnavError unless the file holds a JSON object."""
    data = read_json(path, what)
    if not isinstance(data, dict):
        raise SignnavError(f"{path}: corrupt {what} (a JSON object expected, found {type(data).__name__})")
    return data


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for chunk in iter(lambda: file.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def make_folder(path: str | os.PathLike[str], what: str = "folder") -> Path:
    """Create ``path`` and its parents; SignnavError naming the problem when that cannot be done."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise SignnavError(f"{path}: cannot create the {what}: a file is in the way") from None
    except NotADirectoryError:
        raise SignnavError(f"{path}: cannot create the {what}: a file is in the way") from None
    except OSError as error:
        raise SignnavError(f"{path}: cannot create the {what} ({error.strerror})") from None
    if not os.access(path, os.W_OK):
        raise SignnavError(f"{path}: the {what} is not writable")
    return path
