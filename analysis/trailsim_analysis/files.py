"""Writing files so that a reader never sees half of one, and reading JSON that
may be missing (shared helper: imports no other module of the package, and
nothing outside the standard library, so a Dask worker can use it)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def replace_into(path: str | Path, write, shareable: bool = False) -> Path:
    """Calls write(tmp) for a temporary file beside `path`, then os.replace:
    readers see the old file or the whole new one, never half of one; the
    temporary file is removed when anything fails. `shareable`: the file
    gets the umask's usual mode instead of mkstemp's 0600 (reports)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        if shareable:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def write_synced(tmp: str | Path, text: str) -> None:
    """Writes `text` to `tmp` and flushes it to disk."""
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_json(path: str | Path, data) -> Path:
    """Writes `data` as JSON to `path` through replace_into."""
    return replace_into(path, lambda t: write_synced(t, json.dumps(data, indent=1, sort_keys=False) + "\n"))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Writes `text` to `path` through replace_into, readable by
    all (a report to open and share)."""
    return replace_into(path, lambda t: write_synced(t, text), shareable=True)


def read_json(path: str | Path):
    """The JSON in `path`, or None when it is missing or not valid JSON."""
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None
