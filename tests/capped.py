"""Run the CLI in a child process with a memory cap and a time limit (for inputs that used to blow up)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MEMORY_BYTES = 1024**3  # 1 GiB of address space
TIMEOUT_S = 15.0


def _limit() -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))


def run_capped(*args: str | Path, timeout: float = TIMEOUT_S, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``python -m nfgrip_cli ARGS`` under the caps; a hang raises ``subprocess.TimeoutExpired``."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "nfgrip_cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limit,
        env=env,
        cwd=cwd,
        check=False,
    )
