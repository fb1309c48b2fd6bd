"""The one switch between the compiled kernels (numba) and the numpy code, which give the same numbers:
``NFGRIP_NO_JIT=1`` in the environment chooses numpy, for the learners (:mod:`.learn.jit`) and the
simulator (:mod:`.sim.jit`) alike. Read on every call (a test or a benchmark may switch it)."""

from __future__ import annotations

import os


def no_jit() -> bool:
    """``NFGRIP_NO_JIT`` is set to something other than ``""`` or ``"0"``: run the numpy code."""
    return os.environ.get("NFGRIP_NO_JIT", "") not in ("", "0")
