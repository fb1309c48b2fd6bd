"""Shipped rule bases and scenarios, usable after a plain (non-editable) install from any directory."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from .errors import InputError


def shipped_dir(kind: str) -> Path:
    """``rulebases``, ``scenarios`` or ``mdp``: the installed copy, or the source tree's folder."""
    installed = Path(str(files("nfgrip_cli"))) / "_shipped" / kind
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parent.parent / kind


def shipped_names(kind: str) -> list[str]:
    d = shipped_dir(kind)
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def resolve(name_or_path: str | Path, kind: str) -> Path:
    """A path that exists, else the shipped file of that name (with or without ``.yaml``)."""
    p = Path(name_or_path)
    try:
        if p.exists():
            return p
    except OSError as e:  # e.g. a name too long for the file system
        raise InputError(f"{str(name_or_path)[:200]}: {e.strerror}") from None
    d = shipped_dir(kind)
    stem = p.name[:-5] if p.name.endswith(".yaml") else p.name
    if p.parent == Path(".") or p.parent == Path(kind):
        candidate = d / f"{stem}.yaml"
        if candidate.is_file():
            return candidate
    names = ", ".join(shipped_names(kind)) or "none"
    what = "study" if kind == "studies" else kind[:-1] if kind.endswith("s") else f"{kind} file"
    raise InputError(f"{name_or_path}: no such file, and no shipped {what} of that name (shipped: {names})")
