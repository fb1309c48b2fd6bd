"""Every learner parameter is declared once (``learn/online/params.py``) and reaches every place that
lists it: the dataclass, the training file's block, the file -> parameters mapping and the README's
training-file blocks. A parameter missing from any of them fails here."""

from __future__ import annotations

import math
import re
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest

from nfgrip_cli.build import params_from_block
from nfgrip_cli.errors import InputError
from nfgrip_cli.learn.online.params import (
    NOT_NULL,
    CriticParams,
    Declared,
    GaricParams,
    HybridParams,
    LimiterParams,
    declared,
)
from nfgrip_cli.learn.supervised import SupervisedParams
from nfgrip_cli.specs.training import (
    ADDED_OPTIONS,
    HybridSpec,
    LimiterSpec,
    ReinforcementSpec,
    _Interactions,
    _LimiterStart,
    _Prelabelled,
)

README = Path(__file__).resolve().parent.parent / "README.md"
PERIOD = 0.017

#: (the learner, its training-file block, the block's options that are not the learner's, the README's key)
LEARNERS = [
    (GaricParams, ReinforcementSpec, set(_Interactions.model_fields), "reinforcement"),
    (LimiterParams, LimiterSpec, set(_LimiterStart.model_fields), "limiter"),
    (HybridParams, HybridSpec, set(_Prelabelled.model_fields), "hybrid"),
]
IDS = [c.__name__ for c, *_ in LEARNERS]


def file_names(cls: type[Declared]) -> set[str]:
    return set(declared(cls)) | {o.name for o in cls.derived}


@pytest.mark.parametrize(("cls", "block", "own", "key"), LEARNERS, ids=IDS)
def test_every_field_of_the_learner_is_declared(cls: Any, block: Any, own: set[str], key: str) -> None:
    assert set(declared(cls)) == {f.name for f in fields(cls) if "group" not in f.metadata}


def test_the_hybrid_takes_its_supervised_learner_built() -> None:
    sln = SupervisedParams(eta=0.25)
    assert params_from_block(HybridParams, HybridSpec(), supervised=sln).supervised is sln


@pytest.mark.parametrize(("cls", "block", "own", "key"), LEARNERS, ids=IDS)
def test_the_block_holds_every_declared_field_and_nothing_else(cls: Any, block: Any, own: set[str], key: str) -> None:
    assert set(block.model_fields) == file_names(cls) | own
    assert not own & file_names(cls)
    for name, (_, default, d) in declared(cls).items():
        info = block.model_fields[name]
        assert info.description == d.description(cls.chapter_values)
        file_default = None if d.null is not NOT_NULL and default == d.null else default
        assert info.default == file_default, name


def other_value(kind: type, default: Any, d: Any) -> Any:
    """A value in the declaration's bounds that is not the default (not its null value either)."""
    if d.choices:
        return next(c for c in d.choices if c != default and c != d.null)
    if kind is bool:
        return not default
    lo = d.ge if d.ge is not None else d.gt
    hi = d.le if d.le is not None else d.lt
    steps = [(hi - lo) / 3, (hi - lo) / 2] if hi is not None and hi - lo <= 1 else [1, 2]
    return next(kind(lo + s) for s in steps if kind(lo + s) not in (default, d.null))


@pytest.mark.parametrize(("cls", "block", "own", "key"), LEARNERS, ids=IDS)
def test_the_mapping_carries_every_field(cls: Any, block: Any, own: set[str], key: str) -> None:
    decls = declared(cls)
    for name, (kind, default, d) in decls.items():
        v = other_value(kind, default, d)
        assert v != default, name
        extra = {o.name: None for o in cls.derived if o.sets == name}  # gamma counts only without horizon_s
        p = params_from_block(cls, block(**{name: v, **extra}), PERIOD)
        assert getattr(p, name) == v, name
        others = {n: getattr(p, n) for n in decls if n != name}
        assert others == {n: getattr(params_from_block(cls, block(**extra), PERIOD), n) for n in others}, name
    nulls = {n: None for n, (_, _, d) in decls.items() if d.null is not NOT_NULL}
    p = params_from_block(cls, block(**nulls), PERIOD)
    assert {n: getattr(p, n) for n in nulls} == {n: decls[n][2].null for n in nulls}


@pytest.mark.parametrize(("cls", "block", "own", "key"), LEARNERS[:2], ids=IDS[:2])
def test_horizon_s_sets_gamma(cls: Any, block: Any, own: set[str], key: str) -> None:
    assert params_from_block(cls, block(horizon_s=0.25, gamma=0.1), PERIOD).gamma == math.exp(-PERIOD / 0.25)
    assert params_from_block(cls, block(horizon_s=None, gamma=0.1), PERIOD).gamma == 0.1


@pytest.mark.parametrize(("cls", "block", "own", "key"), LEARNERS, ids=IDS)
def test_the_readme_lists_every_field_of_the_block(cls: Any, block: Any, own: set[str], key: str) -> None:
    # the README's block, and a branch's notes (NOTES-<branch>.md, user docs waiting to be merged into it)
    listed: set[str] = set()
    for k, doc in enumerate([README, *sorted(README.parent.glob("NOTES-*.md"))]):
        m = re.search(rf"```yaml\n(?:.*\n)*?{key}:.*\n((?:  .*\n)+)", doc.read_text(encoding="utf-8"))
        assert m is not None or k > 0, f"README: no yaml block with {key}:"
        listed |= set(re.findall(r"^  (\w+):", m.group(1), flags=re.M)) if m is not None else set()
    assert listed == file_names(cls) | own, sorted(listed ^ (file_names(cls) | own))


def test_the_shared_fields_are_declared_once() -> None:
    shared = {f.name for f in fields(CriticParams)}
    for cls in (GaricParams, LimiterParams):
        assert shared <= set(declared(cls))
        assert all(declared(cls)[n][2] is declared(CriticParams)[n][2] for n in shared)
    # the limiter's own defaults, declared with the shared declarations
    assert LimiterParams().beta1 == 0.05 and GaricParams().beta1 == 0.68


def test_added_options_are_the_declared_ones() -> None:
    assert ADDED_OPTIONS == ("decay_interactions", "exploration_decay_interactions", "stop_after_held", "pairing")


@pytest.mark.parametrize(
    ("cls", "kw", "text"),
    [
        (GaricParams, {"gamma": 1.5}, "gamma must be a finite number in [0, 1], not 1.5"),
        (GaricParams, {"momentum": 1.0}, "momentum must be a finite number in [0, 1), not 1.0"),
        (GaricParams, {"hidden": 2.5}, "hidden must be a whole number in [1, 1000], not 2.5"),
        (GaricParams, {"decay_interactions": 0.0}, "decay_interactions must be a finite number in (0, 1e+06]"),
        (GaricParams, {"stop_after_held": -1}, "stop_after_held must be a whole number in [1, 100000] or 0"),
        (GaricParams, {"pairing": "next"}, 'pairing must be "previous" or "current", not \'next\''),
        (GaricParams, {"sigma_min": 3.0, "sigma_max": 2.0}, "sigma_max must be >= sigma_min"),
        (LimiterParams, {"critic_acceleration": "x"}, '"magnitude", "signed" or "none", not \'x\''),
        (LimiterParams, {"path_cost": -1.0}, "path_cost must be a finite number in [0, 1e+06], not -1.0"),
        (LimiterParams, {"gate": 1}, "gate must be true or false, not 1"),
    ],
)
def test_the_bounds_check_follows_the_declaration(cls: Any, kw: dict[str, Any], text: str) -> None:
    with pytest.raises(InputError) as e:
        cls(**kw)
    assert text in str(e.value)
