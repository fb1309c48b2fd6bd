"""Which code a batch runs on: the compiled kernels of :mod:`.kernels` (numba) or numpy (the same numbers).

``NFGRIP_NO_JIT=1`` in the environment chooses numpy, as it does for the learners' kernels; so does a
missing numba (or one that cannot compile or cache here). Read on every call (a test or a benchmark may
switch it). numba is imported on the first call that wants it, never at module level; and since importing
it and loading the cached kernels costs about 0.3 s, a small job (under :data:`MIN_WORK`) runs on numpy
unless numba is loaded already: a command that simulates a few seeds starts as fast as before.
"""

from __future__ import annotations

import sys
from types import ModuleType

from ..jit import no_jit

MIN_WORK = 100_000
"""the work (batch elements x control periods, or rows of a rule model's batch) from which a process that
has not loaded numba yet loads the kernels (a sweep's chunk, 256 runs of 618 periods, is 158,000; a job of
400,000 or more saves their 0.3 s on its own, a smaller one in the jobs after it)"""

_loaded: list[ModuleType | None] = []  # the kernels module, or None when it cannot be imported; empty: not tried


def sim_kernels(work: int | None = None) -> ModuleType | None:
    """:mod:`nfgrip_cli.sim.kernels`, or None for the numpy code (``NFGRIP_NO_JIT=1``, no numba, or a job of
    ``work`` under :data:`MIN_WORK` in a process without numba)."""
    if no_jit():
        return None
    if not _loaded:
        if work is not None and work < MIN_WORK and "numba" not in sys.modules:
            return None
        try:
            from . import kernels
        except Exception:  # numba is missing, or cannot cache here: the numpy code, the same numbers
            _loaded.append(None)
        else:
            _loaded.append(kernels)
    return _loaded[0]
