"""The on-line learners' numbers, bit for bit: every configuration of ``tests/golden_online.py`` against the
committed hashes in ``tests/golden/online.json``, on the compiled kernels and on the numpy reference
(``NFGRIP_NO_JIT=1``); the one-learner configurations also on the batched loop (``NFGRIP_BATCHED_ONE=1``),
so the float copy of the loop (``learn/online/scalar.py``) is held to the loop itself. A change meant to
change the numbers rewrites the file (``python tests/golden_online.py --save``) and says so; any other
change leaves it as it is."""

from __future__ import annotations

import json

import pytest
from golden_online import CONFIGS, GOLDEN, differences

WANT = json.loads(GOLDEN.read_text())
# a quick subset for ``pytest -m "not slow"``: one learner of each kind on the kernels
QUICK = {"chapter/seed2", "eligibility/seed2", "limiter/seed1", "hierarchy-standard/hierarchy-5.4-5.5/seed1"}


ONE_LEARNER = [name for name in CONFIGS if "seed" in name.split("/")[-1]]  # one learner: the float loop


def _cases() -> list[object]:
    out = []
    for name in CONFIGS:
        for backend in ("kernels", "numpy", "batched"):
            if backend == "batched" and name not in ONE_LEARNER:
                continue
            marks = [] if (name in QUICK and backend == "kernels") else [pytest.mark.slow]
            out.append(pytest.param(name, backend, marks=marks, id=f"{name}[{backend}]"))
    return out


def test_every_configuration_has_committed_hashes() -> None:
    assert sorted(WANT) == sorted(CONFIGS)
    assert all(len(v) > 20 for v in WANT.values())
    assert len(ONE_LEARNER) >= 5  # chapter, eligibility, mdp, hybrid, limiter, hierarchy


@pytest.mark.parametrize(("name", "backend"), _cases())
def test_golden(name: str, backend: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NFGRIP_NO_JIT", raising=False)
    monkeypatch.delenv("NFGRIP_BATCHED_ONE", raising=False)
    if backend == "numpy":
        monkeypatch.setenv("NFGRIP_NO_JIT", "1")
    elif backend == "batched":
        monkeypatch.setenv("NFGRIP_BATCHED_ONE", "1")
    got = CONFIGS[name]()
    bad = differences(name, got, WANT[name])
    assert not bad, f"{len(bad)} hash(es) differ from tests/golden/online.json, e.g. {bad[:5]}"
