"""The one error funnel: library code raises these, the CLI prints them and exits 2.

Anything that is *not* an :class:`NfgripError` is a bug and keeps its traceback.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass

_UNSAFE_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Zl", "Zp"})


def unsafe_character(text: str, allow: str = "") -> str | None:
    """The first character of ``text`` a terminal would act on or reorder (a control character such as
    ESC, a bidirectional override such as U+202E, a zero-width or line-separator character), except those
    in ``allow``; None if there is none."""
    for ch in text:
        if ch not in allow and unicodedata.category(ch) in _UNSAFE_CATEGORIES:
            return ch
    return None


def describe_character(ch: str) -> str:
    """``U+202E (RIGHT-TO-LEFT OVERRIDE)``; a control character has no name: ``U+001B``."""
    name = unicodedata.name(ch, "")
    return f"U+{ord(ch):04X}" + (f" ({name})" if name else "")


def printable(text: str, keep: str = "\n") -> str:
    """``text`` with every character :func:`unsafe_character` finds (but those in ``keep``) written as an
    escape (``\\x1b``, ``\\u202e``): what is shown on a terminal is what the text holds."""
    if unsafe_character(text, keep) is None:
        return text
    return "".join(
        ch if ch in keep or unicodedata.category(ch) not in _UNSAFE_CATEGORIES else ascii(ch)[1:-1] for ch in text
    )


class NfgripError(Exception):
    """A problem the user can act on (bad file, bad value, missing file)."""


@dataclass(frozen=True)
class Problem:
    """One problem found in a file: where it is and what is wrong."""

    loc: str  # field path such as ``rules[3].then.VL``; "" for the whole file
    message: str
    line: int | None = None  # 1-based line in the file, when known

    def render(self, file: str) -> str:
        where = f"{file}:{self.line}" if self.line is not None else file
        return f"{where}: {self.loc}: {self.message}" if self.loc else f"{where}: {self.message}"


class SpecError(NfgripError):
    """A file that does not validate; carries every problem found, not just the first."""

    def __init__(self, file: str, problems: Sequence[Problem]):
        self.file = file
        self.problems = list(problems)
        super().__init__("\n".join(p.render(file) for p in self.problems))


class DataError(NfgripError):
    """A data file (CSV) that cannot be used: names the file, line and column."""


class InputError(NfgripError):
    """A value given on the command line or through the API that cannot be used."""


class DemonstrationError(NfgripError):
    """The operator could not produce the requested number of good trials within the allowed attempts."""
