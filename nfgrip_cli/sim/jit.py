"""Which code a batch runs on: the compiled kernels of :mod:`.kernels` (numba) or numpy (the same numbers).

``NFGRIP_NO_JIT=1`` in the environment chooses numpy, as it does for the learners' kernels; so does a
missing numba (or one that cannot compile or cache here). Read on every call (a test or a benchmark may
switch it); numba is imported on the first call that wants it, never at module level.
"""

from __future__ import annotations

import os
from types import ModuleType

_loaded: list[ModuleType | None] = []  # the kernels module, or None when it cannot be imported; empty: not tried


def sim_kernels() -> ModuleType | None:
    """:mod:`nfgrip_cli.sim.kernels`, or None for the numpy code (``NFGRIP_NO_JIT=1``, or no numba)."""
    if os.environ.get("NFGRIP_NO_JIT", "") not in ("", "0"):
        return None
    if not _loaded:
        try:
            from . import kernels
        except Exception:  # numba is missing, or cannot cache here: the numpy code, the same numbers
            _loaded.append(None)
        else:
            _loaded.append(kernels)
    return _loaded[0]
