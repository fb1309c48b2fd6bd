"""The on-line learners' parameters, each declared once: :class:`CriticParams` (the critic and SAM constants
GARIC and the limiter share), :class:`GaricParams`, :class:`LimiterParams` and :class:`HybridParams`. Pure
Python.

A parameter is a frozen dataclass field made by :func:`param`: its name and type are the field's, its
default the learner's, and its :class:`Param` (the field's metadata) holds the rest: the bounds, the
chapter's value (None: not given), the unit, the doc, and how a training file may say it
(``null`` meaning a value here, e.g. ``inf`` for "no clip"). From the declarations follow:

* the bounds check of every learner (:class:`Declared`'s ``__post_init__``, an :class:`InputError` naming
  each value out of its bounds);
* the training file's blocks (``specs/training.py`` makes their pydantic fields from :func:`declared`);
* the file -> parameters mapping (``build.params_from_block``, generic over :func:`declared`), where a
  file's ``null`` becomes :attr:`Param.null` and a :class:`Derived` file option (``horizon_s``) sets the
  field it names; a :func:`group` field (the hybrid's supervised learner) is given to it built.

A learner that overrides a shared parameter's default redeclares the field with the new default only; its
declaration stays the shared one (:func:`declared` looks it up along the class's bases).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Literal

from ...errors import InputError
from ..supervised import SupervisedParams

Sign = Literal["chapter", "garic"]
Actor = Literal["value", "output"]
Pairing = Literal["previous", "current"]
Acceleration = Literal["magnitude", "signed", "none"]
Transfer = Literal["chapter", "replace", "step"]
DecayFrom = Literal["start", "failure"]


class _NotNull:
    def __repr__(self) -> str:
        return "NOT_NULL"


NOT_NULL: Any = _NotNull()
"""``Param.null`` of a parameter a file cannot give as null"""


@dataclass(frozen=True)
class Param:
    """A learner parameter's declaration (with the field's name, type and default)."""

    doc: str
    """what it is; the training file's description (JSON Schema) is this, plus the chapter's value"""
    chapter: str | None = None
    """the chapter's value (None: not given); for a choice, the option ``chapter`` is the printed form"""
    unit: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple[str, ...] = ()
    """the allowed values of a text parameter"""
    null: Any = NOT_NULL
    """a file may give ``null`` (its default where the learner's default is this), meaning this value"""
    added: bool = False
    """added after training files were written: left out of a dump where null (the files' fingerprints)"""

    def description(self, cite_chapter: bool) -> str:
        return f"{self.doc} (chapter: {self.chapter})" if cite_chapter and self.chapter is not None else self.doc

    def interval(self) -> str:
        lo = f"[{self.ge:g}" if self.ge is not None else f"({self.gt:g}" if self.gt is not None else "(-inf"
        hi = f"{self.le:g}]" if self.le is not None else f"{self.lt:g})" if self.lt is not None else "inf)"
        return f"{lo}, {hi}"

    def problem(self, name: str, kind: type, value: Any) -> str | None:
        """Why ``value`` is not allowed (None: it is)."""
        if self.null is not NOT_NULL and value == self.null:
            return None
        null = "" if self.null is NOT_NULL else f" or {self.null!r}"
        if self.choices:
            if value in self.choices:
                return None
            names = [f'"{c}"' for c in self.choices]
            return f"{name} must be {', '.join(names[:-1])} or {names[-1]}, not {value!r}"
        if kind is bool:
            return None if isinstance(value, bool) else f"{name} must be true or false, not {value!r}"
        try:
            v = float(value)
        except (TypeError, ValueError):
            return f"{name} must be a number, not {value!r}"
        whole = kind is int
        ok = math.isfinite(v) and (not whole or int(v) == v)
        ok = ok and (self.ge is None or v >= self.ge) and (self.gt is None or v > self.gt)
        ok = ok and (self.le is None or v <= self.le) and (self.lt is None or v < self.lt)
        what = "a whole number" if whole else "a finite number"
        return None if ok else f"{name} must be {what} in {self.interval()}{null}, not {value}"


def param(default: Any, doc: str, **declaration: Any) -> Any:
    """A declared parameter: a dataclass field with ``default`` and its :class:`Param` as metadata."""
    return field(default=default, metadata={"param": Param(doc, **declaration)})


def group(factory: Callable[[], Any], doc: str) -> Any:
    """A field holding another learner's parameters (declared there, given to the mapping separately)."""
    return field(default_factory=factory, metadata={"group": doc})


@dataclass(frozen=True)
class Derived:
    """A training-file option that is not a parameter but sets one: ``name: x`` (not null) sets ``sets`` to
    ``rule(x, control period in s)``."""

    name: str
    sets: str
    rule: Callable[[float, float], float]
    default: float | None
    doc: str
    gt: float | None = None
    le: float | None = None


def horizon_s(default: float | None) -> Derived:
    """``horizon_s``: the discount ``gamma = exp(-period / horizon_s)``."""
    return Derived(
        "horizon_s",
        "gamma",
        lambda h, period: math.exp(-period / h),
        default,
        "if given, gamma = exp(-period / horizon_s) instead of gamma",
        gt=0,
        le=1e4,
    )


def declared(cls: type) -> dict[str, tuple[type, Any, Param]]:
    """Every parameter of the learner ``cls``: name -> (type, the learner's default, declaration)."""
    out = {}
    for f in fields(cls):
        if "group" in f.metadata:
            continue
        own = (getattr(c, "__dataclass_fields__", {}).get(f.name) for c in cls.__mro__)
        decl = next((g.metadata["param"] for g in own if g is not None and "param" in g.metadata), None)
        if decl is None:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with param()")
        out[f.name] = (_kind(f.type), f.default, decl)
    return out


def _kind(annotation: Any) -> type:
    """The Python type of a field's (string) annotation: float, int, bool or str (a Literal of choices)."""
    name = annotation if isinstance(annotation, str) else annotation.__name__
    return {"float": float, "int": int, "bool": bool}.get(name, str)


class Declared:
    """A learner's parameters: checked against their declarations when made."""

    chapter_values: ClassVar[bool] = True
    """the chapter gives this learner's values (the declarations' ``chapter``); False: it gives none"""
    derived: ClassVar[tuple[Derived, ...]] = ()
    """the training file's options that set a parameter"""

    def __post_init__(self) -> None:
        problems = [
            msg
            for name, (kind, _, decl) in declared(type(self)).items()
            if (msg := decl.problem(name, kind, getattr(self, name))) is not None
        ]
        problems += self.cross_problems()
        if problems:
            raise InputError("; ".join(problems))

    def cross_problems(self) -> list[str]:
        """Constraints between parameters (none by default)."""
        return []


@dataclass(frozen=True)
class CriticParams(Declared):
    """The critic's (AEN) and SAM's constants GARIC and the limiter share; the defaults are GARIC's (the
    chapter's where it gives them). What :meth:`~nfgrip_cli.learn.garic.Critic.update` reads."""

    gamma: float = param(0.47, "discount per control period", chapter="0.47", ge=0, le=1)
    beta1: float = param(0.68, "critic hidden-layer rate", chapter="0.68", ge=0, le=1e3)
    beta2: float = param(0.45, "critic output-layer rate", chapter="0.45", ge=0, le=1e3)
    eta: float = param(0.75, "actor rate", chapter="0.75", ge=0, le=1e3)
    hidden: int = param(5, "critic hidden units", chapter="5", ge=1, le=1000)
    sgn: Sign = param("chapter", "sgn() in the critic update: {0,1} or ±1", choices=("chapter", "garic"))
    sigma_min: float = param(0.0, "clip of exp(-r̂) from below", ge=0, le=1e6)
    sigma_max: float = param(math.inf, "clip of exp(-r̂) from above (null: none)", ge=0, le=1e6, null=math.inf)
    rhat_clip: float = param(math.inf, "|r̂| clipped to this (null: none)", gt=0, le=1e6, null=math.inf)
    trace_s: float = param(0.3, "eligibility time constant, s", unit="s", gt=0, le=1e4)
    hold_s: float = param(0.0, "an exploration draw is held this long, s", unit="s", ge=0, le=1e4)
    critic_init: float = param(0.1, "critic weights start in ±this", ge=0, le=1e3)

    def cross_problems(self) -> list[str]:
        return [] if self.sigma_max >= self.sigma_min else ["sigma_max must be >= sigma_min"]


def _decay(doc: str) -> Any:
    """A decay schedule's length, in interactions (an option added after training files were written;
    null: no decay)."""
    return param(math.inf, doc, unit="interactions", gt=0, le=1e6, null=math.inf, added=True)


@dataclass(frozen=True)
class GaricParams(CriticParams):
    """GARIC's constants (Section 5.4.2); the defaults are the chapter's where it gives them."""

    derived: ClassVar[tuple[Derived, ...]] = (horizon_s(None),)

    momentum: float = param(0.75, "m of eq. (1)", chapter="0.75", ge=0, lt=1)
    reinforcement_sign: Sign = param("chapter", "eq. (2) as printed (-r) or GARIC's (+r)", choices=("chapter", "garic"))
    sigma0_v: float = param(1.0, "exploration scale, V", unit="V", ge=0, le=100)
    actor: Actor = param(
        "value", "value: eq. (1) with dv/dw; output: eligibility trace of s du/dw", choices=("value", "output")
    )
    decay_interactions: float = _decay(
        "decaying rates: in interaction i (from 0) eta, beta1 and beta2 are scaled by 1 / (1 + i / this) "
        "(null: constant rates, the chapter)"
    )
    exploration_decay_interactions: float = _decay(
        "the same schedule for the exploration scale sigma0_v (null: constant)"
    )
    decay_from: DecayFrom = param(
        "start",
        "where the decay schedules count i from: the trial's start (start), or, per learner, its last "
        "failure (failure): a drop or crush the learner observes (the stop rule's event) sets i to 0 from "
        "the next control period on, and i counts the interactions since the last one with a failure "
        "(null: start)",
        choices=("start", "failure"),
        null="start",
        added=True,
    )
    stop_after_held: int = param(
        0,
        "stop rule: after this many interactions in a row without a failure (a drop or crush the learner "
        "observes) the learner is deployed (greedy, not learning) until its next failure, then learns again "
        "(null: never stops)",
        unit="interactions",
        ge=1,
        le=100_000,
        null=0,
        added=True,
    )
    pairing: Pairing = param(
        "previous",
        "the actor's update after period k's step uses the s and du/dw of period k - 1 (previous) "
        "or of period k, the action the TD error scores (current) (null: previous)",
        choices=("previous", "current"),
        null="previous",
        added=True,
    )


@dataclass(frozen=True)
class LimiterParams(CriticParams):
    """The limiter learner's constants (controller (2) of Figure 5.21; the chapter gives none)."""

    chapter_values: ClassVar[bool] = False
    derived: ClassVar[tuple[Derived, ...]] = (horizon_s(0.5),)

    gamma: float = math.exp(-0.017 / 0.5)  # a 0.5 s horizon at 17 ms, as training/hierarchy-standard.yaml
    beta1: float = 0.05
    beta2: float = 0.05
    eta: float = 0.05  # 0.3 and 1.0 let single learners wander to a_max near 0 on their noise
    sgn: Sign = "garic"
    sigma_max: float = 2.0
    rhat_clip: float = 2.0
    hold_s: float = 0.1
    path_cost: float = param(
        0.5,
        "reward per m/s of path error (sum |a_d - a| * period): a limit's price against slip (mm)",
        unit="mm/(m/s)",
        ge=0,
        le=1e6,
    )
    sigma0_m_s2: float = param(2.0, "exploration scale of |a_max|, m/s^2", unit="m/s^2", ge=0, le=1e3)
    critic_slip: bool = param(False, "the critic also reads the measured slip")
    critic_acceleration: Acceleration = param(
        "magnitude",
        "the critic reads the arm's acceleration as |a|, signed, or not at all",
        choices=("magnitude", "signed", "none"),
    )
    critic_demand: bool = param(False, "the critic also reads the demand |a_d|")
    gate: bool = param(True, "credit a perturbation only where the greedy limit binds (f < |a_d|)")

    @property
    def critic_inputs(self) -> tuple[str, ...]:
        acc = {"signed": ("acceleration",), "magnitude": ("acceleration_magnitude",), "none": ()}
        names: tuple[str, ...] = ("force", "voltage", *acc[self.critic_acceleration])
        if self.critic_slip:
            names = ("slip", *names)
        return (*names, "demand") if self.critic_demand else names


@dataclass(frozen=True)
class HybridParams(Declared):
    """The background supervised network of Section 5.4.3 (eq. 3); the defaults are the chapter's."""

    ok_window_s: float = param(3.0, "a good window: this long in OK, s", chapter="3", unit="s", gt=0, le=600)
    transfer: Transfer = param(
        "chapter",
        "eq. (3): w <- 0.95 w_SLN where within the threshold (chapter), or w <- w_SLN (replace); or every "
        "confidence a step toward w_SLN of at most the threshold (step)",
        choices=("chapter", "replace", "step"),
    )
    threshold: float = param(
        0.05,
        "relative agreement for a transfer (step: the largest step, confidence units)",
        chapter="5 %",
        ge=0,
        le=1e6,
    )
    supervised: SupervisedParams = group(SupervisedParams, "the SLN's learner (the chapter's eta = m = 0.5)")
