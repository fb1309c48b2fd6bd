"""The one error funnel: library code raises these, the CLI prints them and exits 2.

Anything that is *not* an :class:`NfgripError` is a bug and keeps its traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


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
