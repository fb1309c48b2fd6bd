"""The machine a benchmark ran on: every benchmark script prints :func:`machine_line` first, so a table made
from its output says where it was measured (the CPU model and the number of cores, from ``/proc/cpuinfo``)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu(cpuinfo: str | None = None) -> str:
    """``"AMD EPYC, 2 cores"``: the CPU model and the number of logical cores (``/proc/cpuinfo`` where there is
    one, else what the platform module and ``os.cpu_count`` say)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            cpuinfo = ""
    lines = cpuinfo.splitlines()
    models = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name")]
    count = sum(1 for ln in lines if ln.startswith("processor"))
    model = models[0] if models else platform.processor() or platform.machine() or "unknown CPU"
    return f"{model}, {count or os.cpu_count()} cores"


def machine_line() -> str:
    """The first line of a benchmark's output: the machine, the Python and numpy versions."""
    try:
        import numpy

        np_version = numpy.__version__
    except ImportError:  # pragma: no cover - numpy is a dependency
        np_version = "none"
    return f"machine: {cpu()}; Python {platform.python_version()}, numpy {np_version}"
