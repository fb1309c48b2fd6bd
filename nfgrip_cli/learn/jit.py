"""Which code the learners run: the compiled kernels of :mod:`.kernels` (numba) or numpy, the same numbers.

``NFGRIP_NO_JIT=1`` in the environment chooses numpy; so does a missing numba, or one that cannot cache its
kernels here (no writable place). Importing this module imports neither numba nor the kernels.
"""

from __future__ import annotations

from typing import Any

from ..jit import no_jit


def compiled_kernels() -> Any:
    """The module :mod:`.kernels`, or None: run the numpy code (``NFGRIP_NO_JIT=1``, or no numba)."""
    if no_jit():
        return None
    try:
        from . import kernels
    except Exception:  # numba is missing, or cannot cache here: the numpy code, the same numbers
        return None
    return kernels
