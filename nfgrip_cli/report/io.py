"""Atomic output files: a reader never sees a half-written file."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import InputError


def atomic_write_text(
    path: str | Path, text: str, protect: tuple[Path, ...] = (), force: bool = False, force_hint: bool = False
) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"), protect, force, force_hint)


def atomic_write_bytes(
    path: str | Path, data: bytes, protect: tuple[Path, ...] = (), force: bool = False, force_hint: bool = False
) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and an atomic rename.

    ``protect`` lists input files that must never be overwritten unless ``force`` is given
    (``force_hint``: the command has a ``--force`` flag, so the message mentions it).
    """
    p = Path(path)
    if not force:
        for q in protect:
            if q.exists() and p.exists() and p.resolve() == q.resolve():
                hint = " (use --force)" if force_hint else "; choose another output path"
                raise InputError(f"{p}: refusing to overwrite an input file{hint}")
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
