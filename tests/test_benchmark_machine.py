"""Every benchmark script says which machine it ran on: its output starts with the CPU model and core count."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
NOT_BENCHMARKS = {"machine.py", "study_tables.py", "two_plants.py"}  # the helper; formatters (a study's, reports)


def _machine():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("nfgrip_bench_machine", BENCH / "machine.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cpu_from_cpuinfo() -> None:
    info = "processor\t: 0\nmodel name\t: AMD EPYC 7B13\n\nprocessor\t: 1\nmodel name\t: AMD EPYC 7B13\n"
    assert _machine().cpu(info) == "AMD EPYC 7B13, 2 cores"


def test_machine_line_names_cpu_and_cores() -> None:
    assert re.fullmatch(r"machine: .+, \d+ cores; Python \S+, numpy \S+", _machine().machine_line())


def test_every_benchmark_prints_the_machine() -> None:
    scripts = sorted(p.name for p in BENCH.glob("*.py") if p.name not in NOT_BENCHMARKS)
    assert len(scripts) >= 10
    missing = [s for s in scripts if "print(machine_line()" not in (BENCH / s).read_text()]
    assert not missing, f"benchmarks that do not print machine_line(): {missing}"


def test_a_benchmark_starts_with_the_machine_line() -> None:
    out = subprocess.run(
        [sys.executable, str(BENCH / "bench_startup.py"), "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert out.startswith("machine: ")
