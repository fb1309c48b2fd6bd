"""Atomic output files: a reader never sees a half-written file."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import InputError


def atomic_write_text(path: str | Path, text: str, protect: tuple[Path, ...] = (), force: bool = False) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"), protect, force)


def atomic_write_bytes(path: str | Path, data: bytes, protect: tuple[Path, ...] = (), force: bool = False) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and an atomic rename.

    ``protect`` lists input files that must never be overwritten unless ``force`` is given.
    """
    p = Path(path)
    if not force:
        for q in protect:
            if q.exists() and p.exists() and p.resolve() == q.resolve():
                raise InputError(f"{p}: refusing to overwrite an input file (use --force)")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{p}: folder {parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p
