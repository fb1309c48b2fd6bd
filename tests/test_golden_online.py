"""The on-line learners' numbers, bit for bit: every configuration of ``tests/golden_online.py`` against the
committed hashes in ``tests/golden/online.json``, on the compiled kernels and on the numpy reference
(``NFGRIP_NO_JIT=1``). A change meant to change the numbers rewrites the file (``python
tests/golden_online.py --save``) and says so; any other change leaves it as it is."""

from __future__ import annotations

import json

import pytest
from golden_online import CONFIGS, GOLDEN, differences

WANT = json.loads(GOLDEN.read_text())
# a quick subset for ``pytest -m "not slow"``: one learner of each kind on the kernels
QUICK = {"chapter/seed2", "eligibility/seed2", "limiter/seed1", "hierarchy-standard/hierarchy-5.4-5.5/seed1"}


def _cases() -> list[object]:
    out = []
    for name in CONFIGS:
        for backend in ("kernels", "numpy"):
            marks = [] if (name in QUICK and backend == "kernels") else [pytest.mark.slow]
            out.append(pytest.param(name, backend, marks=marks, id=f"{name}[{backend}]"))
    return out


def test_every_configuration_has_committed_hashes() -> None:
    assert sorted(WANT) == sorted(CONFIGS)
    assert all(len(v) > 20 for v in WANT.values())


@pytest.mark.parametrize(("name", "backend"), _cases())
def test_golden(name: str, backend: str, monkeypatch: pytest.MonkeyPatch) -> None:
    if backend == "numpy":
        monkeypatch.setenv("NFGRIP_NO_JIT", "1")
    else:
        monkeypatch.delenv("NFGRIP_NO_JIT", raising=False)
    got = CONFIGS[name]()
    bad = differences(name, got, WANT[name])
    assert not bad, f"{len(bad)} hash(es) differ from tests/golden/online.json, e.g. {bad[:5]}"
