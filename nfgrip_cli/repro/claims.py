"""The rules that decide the chapter's claims (``../shared/DESIGN.md`` §5) from measured numbers. Numpy only.

Each claim's rule is a list of **conditions**, each a sentence, the number it read and whether it holds.
A condition is *core* (the chapter's sentence itself) or *region* (the same away from the training point:
other fault gains, masses, timings, accelerations). The verdict, written next to every claim:

* ``reproduced``: every condition holds;
* ``not reproduced``: no core condition holds;
* ``partly``: anything between.

Interactions count from 1 in the sentences: the failure is in interaction 1, interaction 2 is "the
first after the failure". A run trained after a healthy phase (``healthy_interactions``) counts them from
its interaction with the fault, so they mean the same at every phase; claims 2 and 3 read every phase the
runs list, the chapter's reading (:data:`READING_2`, :data:`READING_3`: which phase, and why) as their core
conditions, the others as region conditions.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..fuzzy.defuzz import BoolArray
from ..fuzzy.membership import FloatArray

VERDICT_RULE = "reproduced when every condition holds; not reproduced when no core condition holds; partly otherwise"


@dataclass(frozen=True)
class Judged:
    """A controller set judged greedy on one condition: every field is (seeds,) (the printed start: (1,))."""

    held: FloatArray
    accel_slip_mm: FloatArray
    total_slip_mm: FloatArray
    path_error_m_s: FloatArray
    path_lag_m: FloatArray
    faulty: bool
    """the condition has a sensor fault"""


@dataclass(frozen=True)
class RunOutcome:
    """What one run of an experiment measured."""

    label: str
    held: FloatArray | None = None
    """(interactions, seeds) held through each interaction of the trial from the one with the fault (after
    the training's healthy phase, if it has one); None: no interactions"""
    diverged: FloatArray | None = None
    judged: dict[str, Judged] = field(default_factory=dict)
    printed: dict[str, Judged] = field(default_factory=dict)
    """the start controller (the chapter's printed tables), judged the same way"""
    possible_rules: int = 0
    nonzero_rules: FloatArray | None = None
    """(seeds,) confidences above 1e-4 after learning"""
    healthy: int = 0
    """the healthy interactions before the fault's interaction of the trial ``held`` is from"""
    after_fault: dict[int, FloatArray] = field(default_factory=dict)
    """the run's trials by healthy phase N (``healthy_interactions``): N -> (interactions from the one with
    the fault, seeds) held; empty: the one trial of ``held``"""

    curves: Curves | None = None
    """the ``thresholds:`` grid judged (None: the experiment has none)"""

    def from_fault(self) -> dict[int, FloatArray]:
        """held from the fault's interaction on, by healthy phase (the one trial of ``held`` if no phases)."""
        if self.after_fault:
            return dict(self.after_fault)
        return {} if self.held is None else {self.healthy: self.held}


@dataclass(frozen=True)
class Curves:
    """A run's final controllers over the ``thresholds:`` grid: the acceleration-phase slip and whether each
    seed held, ``(masses, heights, seeds)``."""

    masses_kg: tuple[float, ...]
    heights_m_s2: tuple[float, ...]
    slip_mm: FloatArray
    held: FloatArray
    core_mass_kg: float = 0.1
    slip_threshold_mm: float = 1.0
    resamples: int = 2000
    name: str = ""
    """the run's id (what seeds its intervals: the same numbers get the same interval in every claim)"""

    @property
    def censor(self) -> float:
        """a* of a seed that slips nowhere on the grid: one step above the top (shown as "> top")"""
        h = self.heights_m_s2
        return h[-1] + (h[-1] - h[-2] if len(h) > 1 else 1.0)

    def slips(self, m: int) -> BoolArray:
        """``(heights, seeds)``: the acceleration phase slips >= the threshold (or the object is not held)."""
        return (self.slip_mm[m] >= self.slip_threshold_mm) | (self.held[m] < 0.5)

    def a_star(self, m: int) -> FloatArray:
        """``(seeds,)``: each seed's smallest height that slips at mass ``m`` (:attr:`censor` if none)."""
        sl = self.slips(m)
        h = np.asarray(self.heights_m_s2)
        return np.where(sl.any(axis=0), h[np.argmax(sl, axis=0)], self.censor)


@dataclass
class Condition:
    text: str
    value: Any
    holds: bool
    core: bool = True
    interval: Any = None
    """the percentile-bootstrap 95 % interval of each number the condition compares ({name: [lo, hi]})"""


def _frac(x: FloatArray) -> float:
    return float(np.mean(x)) if np.size(x) else float("nan")


def _pct(x: float) -> str:
    return "n/a" if x != x else f"{100 * x:.0f} %"


def verdict(conditions: Sequence[Condition]) -> str:
    if conditions and all(c.holds for c in conditions):
        return "reproduced"
    if not any(c.holds for c in conditions if c.core):
        return "not reproduced"
    return "partly"


def _result(
    claim: str, conditions: list[Condition], numbers: dict[str, Any], reading: str | None = None
) -> dict[str, Any]:
    out = {
        "claim": claim,
        "verdict": verdict(conditions),
        "rule": VERDICT_RULE,
        "conditions": [
            {"text": c.text, "value": c.value, "holds": bool(c.holds), "core": bool(c.core), "interval": c.interval}
            for c in conditions
        ],
        "numbers": numbers,
    }
    if reading is not None:  # which protocol point the core conditions read, and why
        out["reading"] = reading
    return out


# ----------------------------------------------------------------------------- intervals
def _seed_of(key: str) -> tuple[int, ...]:
    """A bootstrap's seed from what it summarises (the same numbers give the same interval on a rerun)."""
    return (zlib.crc32(key.encode()),)


def stat(values: ArrayLike, key: str, which: str = "median", resamples: int = 2000) -> tuple[float, float, float]:
    """``(value, lo, hi)``: the median (or mean) of ``values`` with its percentile-bootstrap 95 % interval
    (:func:`nfgrip_cli.repro.study_results.bootstrap`, seeded by ``key``)."""
    from .study_results import bootstrap

    b = bootstrap(np.asarray(values, dtype=float).ravel(), resamples, _seed_of(key))
    return b[which], b[f"{which}_lo"], b[f"{which}_hi"]


def _held_ci(x: FloatArray, key: str) -> list[float]:
    """The 95 % interval of a held fraction (the mean of 0/1 per seed, or per seed-interaction)."""
    _, lo, hi = stat(x, key, "mean")
    return [lo, hi]


def _failed_ci(held: FloatArray, key: str) -> list[float]:
    """The 95 % interval of a failed fraction (one minus held)."""
    lo, hi = _held_ci(held, key)
    return [1.0 - hi, 1.0 - lo]


def _fmt_ci(v: Sequence[float], unit: str = "", top: float | None = None) -> str:
    """``1.2 [0.8, 1.9] mm``; with ``top`` a value above it (a censored a*) is ``> top``."""

    def one(x: float) -> str:
        if x != x:
            return "n/a"
        return f"> {top:g}" if top is not None and x > top else f"{x:.1f}"

    return f"{one(v[0])} [{one(v[1])}, {one(v[2])}]{unit}"


# ----------------------------------------------------------------------------- thresholds (claims 4-6)
@dataclass(frozen=True)
class Compared:
    """Two runs' curves at one mass: each one's a* and its slip over the band where either slips
    (per seed the mean over the band's heights), ``(median, lo, hi)`` each."""

    mass_kg: float
    band_m_s2: tuple[float, ...]
    """the heights where either run's median slip is >= the threshold and not both drop the object in
    most seeds (empty: neither slips on the grid, or only where both drop)"""
    a_star: tuple[tuple[float, float, float], tuple[float, float, float]]
    band_slip: tuple[tuple[float, float, float], tuple[float, float, float]]
    top: float

    @property
    def decidable(self) -> bool:
        """Something slips: a comparison of two runs that slip nowhere would compare two zeros."""
        return bool(self.band_m_s2)

    def a_star_higher(self) -> bool:
        """The first run's a* interval lies above the second's."""
        return self.a_star[0][1] > self.a_star[1][2]

    def band_lower(self) -> bool:
        """The first run's band slip interval lies below the second's."""
        return self.band_slip[0][2] < self.band_slip[1][1]

    def intervals(self, names: tuple[str, str]) -> dict[str, list[float]]:
        out = {}
        for k, n in enumerate(names):
            out[f"a_star_m_s2 {n}"] = [self.a_star[k][1], self.a_star[k][2]]
            out[f"band_slip_mm {n}"] = [self.band_slip[k][1], self.band_slip[k][2]]
        return out

    def text(self, names: tuple[str, str]) -> str:
        band = f"{self.band_m_s2[0]:g}-{self.band_m_s2[-1]:g} m/s^2" if self.band_m_s2 else "none"
        return (
            f"a* {_fmt_ci(self.a_star[0], top=self.top)} vs {_fmt_ci(self.a_star[1], top=self.top)} m/s^2, slip "
            f"over the band where either slips and not both drop ({band}) {_fmt_ci(self.band_slip[0])} vs "
            f"{_fmt_ci(self.band_slip[1])} mm ({names[0]} vs {names[1]}; medians, 95 % intervals)"
        )

    def numbers(self, names: tuple[str, str]) -> dict[str, Any]:
        return {
            "mass_kg": self.mass_kg,
            "band_m_s2": list(self.band_m_s2),
            **{f"a_star_m_s2 {n}": list(self.a_star[k]) for k, n in enumerate(names)},
            **{f"band_slip_mm {n}": list(self.band_slip[k]) for k, n in enumerate(names)},
        }


def compare_curves(a: Curves, b: Curves, m: int) -> Compared:
    """Runs ``a`` and ``b`` at mass index ``m`` (both judged on the same grid)."""
    thr = a.slip_threshold_mm
    med_a, med_b = np.median(a.slip_mm[m], axis=1), np.median(b.slip_mm[m], axis=1)
    # where either slips, but not where both drop the object in most seeds (the slip is then the fingers'
    # length, not the grip's: two drops compare the same saturated number)
    dropped = (np.mean(a.held[m], axis=1) < 0.5) & (np.mean(b.held[m], axis=1) < 0.5)
    either = ((med_a >= thr) | (med_b >= thr)) & ~dropped
    band = tuple(float(h) for h, e in zip(a.heights_m_s2, either, strict=True) if e)

    def band_slip(c: Curves) -> tuple[float, float, float]:
        if not band:
            return (math.nan, math.nan, math.nan)
        key = f"{c.name} {c.masses_kg[m]} band {band}"
        return stat(c.slip_mm[m][either].mean(axis=0), key, resamples=c.resamples)

    top = a.heights_m_s2[-1]
    return Compared(
        a.masses_kg[m],
        band,
        (_a_star(a, m), _a_star(b, m)),
        (band_slip(a), band_slip(b)),
        top,
    )


def _a_star(c: Curves, m: int) -> tuple[float, float, float]:
    return stat(c.a_star(m), f"{c.name} {c.masses_kg[m]} a*", resamples=c.resamples)


def curve_numbers(c: Curves) -> dict[str, Any]:
    """A run's curves for report.json and the figure: per mass, each height's median slip with its
    interval, and a*."""
    out: dict[str, Any] = {"heights_m_s2": list(c.heights_m_s2), "slip_threshold_mm": c.slip_threshold_mm}
    per: dict[str, Any] = {}
    for m, mass in enumerate(c.masses_kg):
        pts = [
            stat(c.slip_mm[m, h], f"{c.name} {mass} {hh}", resamples=c.resamples) for h, hh in enumerate(c.heights_m_s2)
        ]
        per[f"{1000 * mass:g} g"] = {
            "mass_kg": mass,
            "slip_mm": [p[0] for p in pts],
            "slip_mm_lo": [p[1] for p in pts],
            "slip_mm_hi": [p[2] for p in pts],
            "held": [float(np.mean(c.held[m, h])) for h in range(len(c.heights_m_s2))],
            "a_star_m_s2": list(_a_star(c, m)),
            "a_star_censored_above_m_s2": c.heights_m_s2[-1],
        }
    out["masses"] = per
    return out


def _threshold_conditions(
    a: RunOutcome, b: RunOutcome, names: tuple[str, str], claim: str, what: str, wins: Callable[[Compared], bool]
) -> tuple[list[Condition], dict[str, Any]]:
    """The core condition (the core mass) and the region one (the other masses, >= 2/3 of those that can be
    decided) of ``what`` read from the two runs' curves; masses where neither slips are numbers only."""
    assert a.curves is not None and b.curves is not None
    ca, cb = a.curves, b.curves
    conds: list[Condition] = []
    numbers: dict[str, Any] = {"compared": {}, "undecided": []}
    region_wins, region_n, region_iv = [], 0, {}
    for m, mass in enumerate(ca.masses_kg):
        cmp = compare_curves(ca, cb, m)
        label = f"{1000 * mass:g} g"
        numbers["compared"][label] = cmp.numbers(names)
        if not cmp.decidable:
            numbers["undecided"].append(label)
            continue
        ok = wins(cmp)
        if mass == ca.core_mass_kg:
            conds.append(
                Condition(f"{what} at {label}: {cmp.text(names)}", cmp.numbers(names), ok, True, cmp.intervals(names))
            )
        else:
            region_n += 1
            region_iv[label] = cmp.intervals(names)
            if ok:
                region_wins.append(label)
    if region_n:
        text = f"{what} at >= 2/3 of the other masses where either slips ({len(region_wins)} of {region_n}: "
        text += f"{', '.join(region_wins) or 'none'})"
        conds.append(Condition(text, len(region_wins), 3 * len(region_wins) >= 2 * region_n, False, region_iv))
    return conds, numbers


def _split(judged: Mapping[str, Judged]) -> tuple[dict[str, Judged], dict[str, Judged]]:
    healthy = {k: v for k, v in judged.items() if not v.faulty}
    faulty = {k: v for k, v in judged.items() if v.faulty}
    return healthy, faulty


CLAIMS = {
    "1": "the supervised controller grips under normal conditions and drops the object after a sensor failure",
    "2": "reinforcement learning drops in the first interaction after the failure and has learned to hold by the fifth",
    "3": "the hybrid holds in the first interaction after the failure, where supervised fails",
    "4": "with acceleration feedback the slip under the arm's accelerations drops",
    "5": "the hierarchical controller needs far fewer rules (188) and does slightly better",
    "6": "adding the acceleration limiter removes the slip caused by acceleration",
    "7": "the learned rule tables read like Tables 5.1-5.6",
}


SHORT = {
    "1": "supervised drops after the failure",
    "2": "RL recovers by the 5th interaction",
    "3": "hybrid holds in the 1st after",
    "4": "acceleration feedback cuts slip",
    "5": "hierarchy: 188 rules, as good",
    "6": "limiter removes the slip",
    "7": "learned tables read like 5.1-5.6",
}
"""the claims in a few words, for the console's summary table"""


def claim_1(sup: RunOutcome) -> dict[str, Any]:
    assert sup.held is not None
    healthy, faulty = _split(sup.judged)
    h = min((_frac(j.held) for j in healthy.values()), default=float("nan"))
    lowest = min(healthy, key=lambda k: _frac(healthy[k].held)) if healthy else None
    after = np.asarray(sup.held[1:], dtype=float)
    dropped = 1.0 - _frac(after)
    fault_held = np.concatenate([j.held for j in faulty.values()]) if faulty else np.zeros(0)
    fault_drop = 1.0 - _frac(fault_held) if faulty else float("nan")

    # per seed: the fraction of its interactions after the failure that failed (the seeds are what vary)
    per_seed = after.mean(axis=0) if after.size else after
    conds = [
        Condition(
            f"held on every no-fault condition in >= 90 % of seeds (lowest: {_pct(h)})",
            h,
            h >= 0.9,
            True,
            {f"held {lowest}": _held_ci(healthy[lowest].held, f"supervised {lowest} held")} if lowest else None,
        ),
        Condition(
            f"a failure in >= 90 % of the seed-interactions after the failure ({_pct(dropped)})",
            dropped,
            dropped >= 0.9,
            True,
            {"failed after the failure": _failed_ci(per_seed, "supervised after held")},
        ),
    ]
    if faulty:
        conds.append(
            Condition(
                f"fails in >= 50 % of (condition, seed) on the other fault conditions, greedy ({_pct(fault_drop)})",
                fault_drop,
                fault_drop >= 0.5,
                core=False,
                interval={"failed on the fault conditions": _failed_ci(fault_held, "supervised fault held")},
            )
        )
    numbers = {
        "healthy_held": {k: _frac(j.held) for k, j in healthy.items()},
        "failed_after_fault_fraction": dropped,
        "held_per_interaction": [_frac(r) for r in sup.held],
        "fault_conditions_held": {k: _frac(j.held) for k, j in faulty.items()},
    }
    return _result(CLAIMS["1"], conds, numbers)


READING_2 = (
    "read at N = 0 healthy interactions before the fault (the chapter's protocol: Section 5.5 seeds "
    "reinforcement learning with Table 5.1 (i) and introduces the sensor failure 'during the (absolute) first "
    "interaction' of the trial, the first after it being the second); after N = 10 or 30 healthy interactions "
    "(a learner that has operated first) the same two sentences are region conditions: on-line adaptation to "
    "an unanticipated change should not need a learner that has just started"
)
READING_3 = (
    "read at the shortest healthy phase N > 0 measured (10 in figure-5.12): Figure 5.12 shows 'the hybrid "
    "trained system' in the first interaction after the failure, and the hybrid's background network learns "
    "only from good windows (3 s in OK), which no interaction whose fault comes at 5.5 s, after the push at "
    "3 s, can give, so the hybrid's Table 5.1 (iii) came from earlier operation; N = 0 (Figure 5.11's "
    "protocol) and the longer phases are region conditions. Interactions count from the one with the fault "
    "at every N"
)
"""which healthy phase N each claim's core conditions read (claims 2 and 3), and why"""


def _after(n: int) -> str:
    return "" if n == 0 else f" after {n} healthy interactions"


def claim_2(rl: RunOutcome, by: int = 5) -> dict[str, Any]:
    assert rl.held is not None
    phases = rl.from_fault()
    reading = 0 if 0 in phases else min(phases)
    idx = by  # interaction index (0-based, from the fault's) of the by-th after the failure
    healthy, faulty = _split(rl.judged)
    h = min((_frac(j.held) for j in healthy.values()), default=float("nan"))
    lowest = min(healthy, key=lambda k: _frac(healthy[k].held)) if healthy else None
    fault_held = np.concatenate([j.held for j in faulty.values()]) if faulty else np.zeros(0)
    f = _frac(fault_held) if faulty else float("nan")
    conds: list[Condition] = []
    by_n: dict[str, Any] = {}
    for n in sorted(phases, key=lambda n: (n != reading, n)):
        held = phases[n]
        first = 1.0 - _frac(held[1]) if held.shape[0] > 1 else float("nan")
        later = _frac(held[idx]) if idx < held.shape[0] else float("nan")
        first_iv = _failed_ci(held[1], f"reinforcement {n} held 2") if held.shape[0] > 1 else None
        later_iv = _held_ci(held[idx], f"reinforcement {n} held {idx + 1}") if idx < held.shape[0] else None
        core, at = n == reading, _after(n)
        conds += [
            Condition(
                f"a failure in interaction 2 (the first after the failure){at} in >= 50 % of seeds ({_pct(first)})",
                first,
                first >= 0.5,
                core,
                None if first_iv is None else {"failed in interaction 2": first_iv},
            ),
            Condition(
                f"held through interaction {idx + 1} (the {by}th after the failure){at} in >= 80 % of seeds "
                f"({_pct(later)})",
                later,
                later >= 0.8,
                core,
                None if later_iv is None else {f"held through interaction {idx + 1}": later_iv},
            ),
        ]
        by_n[str(n)] = {
            "failed_first_after_fraction": first,
            f"held_interaction_{idx + 1}_fraction": later,
            "held_per_interaction": [_frac(r) for r in held],
        }
        if core:
            conds.append(
                Condition(
                    f"the final controller, greedy, holds every no-fault condition in >= 90 % of seeds "
                    f"(lowest: {_pct(h)})",
                    h,
                    h >= 0.9,
                    False,
                    {f"held {lowest}": _held_ci(healthy[lowest].held, f"reinforcement {lowest} held")}
                    if lowest
                    else None,
                )
            )
            if faulty:
                conds.append(
                    Condition(
                        f"the final controller, greedy, holds the fault conditions not trained on in "
                        f">= 80 % of (condition, seed) ({_pct(f)})",
                        f,
                        f >= 0.8,
                        False,
                        {"held on the fault conditions": _held_ci(fault_held, "reinforcement fault held")},
                    )
                )
    main = by_n[str(reading)]
    numbers = {
        "failed_first_after_fraction": main["failed_first_after_fraction"],
        f"held_interaction_{idx + 1}_fraction": main[f"held_interaction_{idx + 1}_fraction"],
        "held_per_interaction": main["held_per_interaction"],
        "greedy_held": {k: _frac(j.held) for k, j in rl.judged.items()},
        "diverged_fraction": _frac(rl.diverged) if rl.diverged is not None else None,
        "chapter_healthy_interactions": reading,
        "by_healthy_interactions": by_n,
    }
    return _result(CLAIMS["2"], conds, numbers, READING_2)


def claim_3(sup: RunOutcome, rl: RunOutcome, hy: RunOutcome, learned: RunOutcome | None = None) -> dict[str, Any]:
    """Claim 3 against two supervised comparators. The core one is the printed Table 5.1 (i), frozen: the
    chapter's comparator (Figure 5.12's dashed line is Figure 5.10's supervised controller) and the hybrid's
    own start. The second, a control, is the table nfgrip's supervised learning learns from the operator
    demonstrations the hybrid is given as its pre-labelled data (learner k: seed k's), frozen: where the
    hybrid beats the printed table but not this one, its advantage is the demonstrations', not on-line
    learning's (a condition, not core; read when the experiment has the run ``supervised-learned``).

    "More often" means more often beyond the seeds' noise: the hybrid's 95 % interval of the held fraction
    lies above the comparator's (one seed of twenty is not "more often")."""
    assert sup.held is not None and rl.held is not None and hy.held is not None
    ps, pr, ph = sup.from_fault(), rl.from_fault(), hy.from_fault()
    pl = learned.from_fault() if learned is not None else {}
    common = sorted(set(ps) & set(pr) & set(ph)) or [sup.healthy]
    reading = min((n for n in common if n > 0), default=common[0])
    conds: list[Condition] = []
    by_n: dict[str, Any] = {}
    for n in sorted(common, key=lambda n: (n != reading, n)):
        h, r, s = _frac(ph[n][1]), _frac(pr[n][1]), _frac(ps[n][1])
        ih, ir, i_s = (_held_ci(p[n][1], f"{w} {n} held 2") for p, w in ((ph, "hybrid"), (pr, "rl"), (ps, "sup")))
        core, at = n == reading, _after(n)
        conds += [
            Condition(
                f"the hybrid holds through interaction 2{at} in >= 50 % of seeds ({_pct(h)})",
                h,
                h >= 0.5,
                core,
                {"hybrid held": ih},
            ),
            Condition(
                f"more often than supervised, the printed Table 5.1 (i){at}, intervals apart ({_pct(h)} vs {_pct(s)})",
                (h, s),
                ih[0] > i_s[1],
                core,
                {"hybrid held": ih, "supervised held": i_s},
            ),
            Condition(
                f"more often than reinforcement alone{at}, intervals apart ({_pct(h)} vs {_pct(r)})",
                (h, r),
                ih[0] > ir[1],
                core,
                {"hybrid held": ih, "reinforcement held": ir},
            ),
        ]
        by_n[str(n)] = {
            "hybrid": h,
            "reinforcement": r,
            "supervised": s,
            "hybrid_held_per_interaction": [_frac(x) for x in ph[n]],
        }
        if n in pl:
            sl, il = _frac(pl[n][1]), _held_ci(pl[n][1], f"learned {n} held 2")
            conds.append(
                Condition(
                    f"more often than the supervised table learned from the same demonstrations{at}, intervals "
                    f"apart ({_pct(h)} vs {_pct(sl)})",
                    (h, sl),
                    ih[0] > il[1],
                    False,
                    {"hybrid held": ih, "learned supervised held": il},
                )
            )
            by_n[str(n)]["supervised_learned"] = sl
            by_n[str(n)]["supervised_learned_held_per_interaction"] = [_frac(x) for x in pl[n]]
    numbers = dict(by_n[str(reading)]) | {
        "core_comparator": "supervised (the printed Table 5.1 (i): the chapter's comparator and the hybrid's start)",
        "chapter_healthy_interactions": reading,
        "by_healthy_interactions": by_n,
    }
    return _result(CLAIMS["3"], conds, numbers, READING_3)


def _held_slip(j: Judged) -> float:
    """Mean acceleration-phase slip of the seeds that held (NaN if none held)."""
    ok = j.held > 0.5
    return float(np.mean(j.accel_slip_mm[ok])) if ok.any() else float("nan")


def _better(a: Judged, b: Judged) -> bool:
    """``a`` does better than ``b``: holds more often, or as often with less acceleration slip."""
    ha, hb = _frac(a.held), _frac(b.held)
    if ha != hb:
        return ha > hb
    sa, sb = _held_slip(a), _held_slip(b)
    return bool(sa == sa and sb == sb and sa < sb)


def _at_least_as_good(a: Judged, b: Judged, tol_mm: float = 0.5) -> bool:
    ha, hb = _frac(a.held), _frac(b.held)
    if ha != hb:
        return ha > hb
    sa, sb = _held_slip(a), _held_slip(b)
    return bool(sa == sa and sb == sb and sa <= sb + tol_mm)


def _region(what: str, wins: Sequence[str], others: Sequence[str]) -> list[Condition]:
    """The region condition of claims 4-6: ``what`` on >= 2/3 of the conditions not trained on (none: no
    condition)."""
    if not others:
        return []
    text = f"{what} on >= 2/3 of the conditions not trained on ({len(wins)} of {len(others)}: "
    text += f"{', '.join(wins) or 'none'})"
    return [Condition(text, len(wins), 3 * len(wins) >= 2 * len(others), core=False)]


def _conditions_pair(a: RunOutcome, b: RunOutcome) -> tuple[str, list[str]]:
    names = [k for k in a.judged if k in b.judged]
    return names[0], names[1:]


def _judged_numbers(runs: Mapping[str, RunOutcome]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for rid, r in runs.items():
        out[rid] = {
            k: {
                "held": _frac(j.held),
                "accel_slip_mm_mean": float(np.mean(j.accel_slip_mm)),
                "accel_slip_mm_min": float(np.min(j.accel_slip_mm)),
                "accel_slip_mm_max": float(np.max(j.accel_slip_mm)),
                "total_slip_mm_mean": float(np.mean(j.total_slip_mm)),
                "path_error_m_s_mean": float(np.mean(j.path_error_m_s)),
                "path_lag_m_mean": float(np.mean(j.path_lag_m)),
            }
            for k, j in r.judged.items()
        }
        out[rid]["printed"] = {
            k: {"held": _frac(j.held), "accel_slip_mm": float(j.accel_slip_mm[0])} for k, j in r.printed.items()
        }
    return out


def _both_hold(a: RunOutcome, b: RunOutcome, names: tuple[str, str], main: str, core: bool = True) -> Condition:
    ja, jb = a.judged[main], b.judged[main]
    both = min(_frac(ja.held), _frac(jb.held))
    iv = {f"held {names[0]}": _held_ci(ja.held, f"{names[0]} {main} held")}
    iv[f"held {names[1]}"] = _held_ci(jb.held, f"{names[1]} {main} held")
    return Condition(
        f"both hold {main} in >= 90 % of seeds (the grip survives the pulses; lowest {_pct(both)})",
        both,
        both >= 0.9,
        core,
        iv,
    )


def _with_curves(
    a: RunOutcome,
    b: RunOutcome,
    names: tuple[str, str],
    claim: str,
    what: str,
    wins: Callable[[Compared], bool],
    hold_core: bool = True,
) -> dict[str, Any]:
    """Claims 4-6 read from the ``thresholds:`` grid: both hold the first condition (a core condition with
    ``hold_core``), and ``what`` at the core mass and over the others; the named conditions are shown, not
    judged."""
    main, _ = _conditions_pair(a, b)
    conds = [_both_hold(a, b, names, main, hold_core)]
    more, numbers = _threshold_conditions(a, b, names, claim, what, wins)
    conds += more
    assert a.curves is not None and b.curves is not None
    numbers["curves"] = {names[0]: curve_numbers(a.curves), names[1]: curve_numbers(b.curves)}
    numbers["conditions"] = _judged_numbers({names[0]: a, names[1]: b})
    return _result(CLAIMS[claim], conds, numbers)


def claim_4(nofb: RunOutcome, fb: RunOutcome) -> dict[str, Any]:
    if fb.curves is not None and nofb.curves is not None:
        return _with_curves(
            fb,
            nofb,
            ("feedback", "no-feedback"),
            "4",
            "feedback reduces slip (a* higher, or the slip over the band lower, intervals apart)",
            lambda c: c.a_star_higher() or c.band_lower(),
        )
    main, others = _conditions_pair(nofb, fb)
    a, b = fb.judged[main], nofb.judged[main]
    both = min(_frac(a.held), _frac(b.held))
    paired = (a.held > 0.5) & (b.held > 0.5)
    less = float(np.mean(a.accel_slip_mm[paired] < b.accel_slip_mm[paired])) if paired.any() else float("nan")
    wins = [k for k in others if _better(fb.judged[k], nofb.judged[k])]
    conds = [
        Condition(
            f"both hold {main} in >= 90 % of seeds (the grip survives the pulses; lowest {_pct(both)})",
            both,
            both >= 0.9,
        ),
        Condition(
            f"with feedback the acceleration-phase slip on {main} is lower, seed by seed, in >= 80 % of "
            f"the seeds where both held ({_pct(less)}; mean {_held_slip(a):.1f} vs {_held_slip(b):.1f} mm)",
            less,
            less >= 0.8,
        ),
    ]
    conds += _region("with feedback does better", wins, others)
    return _result(CLAIMS["4"], conds, _judged_numbers({"no-feedback": nofb, "feedback": fb}))


def _as_good(c: Compared, tol_mm: float = 0.5) -> bool:
    """The first run is not worse: its a* interval not wholly below the second's, and its band slip interval
    not wholly above the second's by more than ``tol_mm``."""
    lower_a = c.a_star[0][2] < c.a_star[1][1]
    more_slip = c.band_slip[0][1] > c.band_slip[1][2] + tol_mm
    return not lower_a and not more_slip


def claim_5(fb: RunOutcome, hi: RunOutcome) -> dict[str, Any]:
    if fb.curves is not None and hi.curves is not None:
        res = _with_curves(
            hi,
            fb,
            ("hierarchy", "feedback"),
            "5",
            "the hierarchy is at least as good (its a* interval not below, its band slip not above by "
            "more than 0.5 mm beyond the intervals)",
            _as_good,
            hold_core=False,
        )
        res["numbers"]["possible_rules"] = {"feedback": fb.possible_rules, "hierarchy": hi.possible_rules}
        res["numbers"]["structure"] = (
            f"possible rules {hi.possible_rules} vs {fb.possible_rules} (a fact of the structures: shown, not evidence)"
        )
        return res
    main, others = _conditions_pair(fb, hi)
    ok = _at_least_as_good(hi.judged[main], fb.judged[main])
    wins = [k for k in others if _at_least_as_good(hi.judged[k], fb.judged[k])]
    a, b = hi.judged[main], fb.judged[main]
    conds = [
        Condition(
            f"at least as good on {main}: holds as often and its acceleration slip within 0.5 mm "
            f"(held {_pct(_frac(a.held))} vs {_pct(_frac(b.held))}; slip {_held_slip(a):.1f} vs "
            f"{_held_slip(b):.1f} mm)",
            (_held_slip(a), _held_slip(b)),
            ok,
        ),
    ]
    conds += _region("at least as good", wins, others)
    numbers = _judged_numbers({"feedback": fb, "hierarchy": hi})
    numbers["possible_rules"] = {"feedback": fb.possible_rules, "hierarchy": hi.possible_rules}
    numbers["structure"] = (
        f"possible rules {hi.possible_rules} vs {fb.possible_rules} (a fact of the structures: shown, not evidence)"
    )
    return _result(CLAIMS["5"], conds, numbers)


def _removes(c: Compared) -> bool:
    """The first run (the limiter) removes >= 90 % of the second's slip over the band, intervals apart."""
    (la, _, lhi), (ha, hlo, _) = c.band_slip
    return la <= 0.1 * ha and lhi < hlo


def claim_6(hi: RunOutcome, lim: RunOutcome) -> dict[str, Any]:
    if hi.curves is not None and lim.curves is not None:
        res = _with_curves(
            lim,
            hi,
            ("limiter", "hierarchy"),
            "6",
            "the limiter removes >= 90 % of the slip over the band (median, intervals apart)",
            _removes,
        )
        j = lim.judged[_conditions_pair(hi, lim)[0]]
        res["numbers"]["cost"] = {
            "path_error_m_s_mean": float(np.mean(j.path_error_m_s)),
            "path_lag_m_mean": float(np.mean(j.path_lag_m)),
        }
        return res
    main, others = _conditions_pair(hi, lim)
    a, b = lim.judged[main], hi.judged[main]
    sa, sb = float(np.mean(a.accel_slip_mm)), float(np.mean(b.accel_slip_mm))
    removed = 1.0 - sa / sb if sb > 0 else float("nan")
    held = _frac(a.held)
    wins = [
        k
        for k in others
        if _frac(lim.judged[k].held) >= _frac(hi.judged[k].held)
        and float(np.mean(lim.judged[k].accel_slip_mm)) <= 0.1 * max(float(np.mean(hi.judged[k].accel_slip_mm)), 1e-9)
    ]
    conds = [
        Condition(
            f"with the limiter the object is held on {main} in >= 90 % of seeds ({_pct(held)})",
            held,
            held >= 0.9,
            True,
            {"held limiter": _held_ci(a.held, f"limiter {main} held")},
        )
    ]
    if sb > 0:  # no slip without the limiter: nothing to remove (0 vs 0 mm is not a condition)
        conds.append(
            Condition(
                f"the limiter removes >= 90 % of the acceleration-phase slip on {main} ({_pct(removed)}: "
                f"{sa:.1f} vs {sb:.1f} mm)",
                removed,
                removed >= 0.9,
                True,
                {
                    "accel_slip_mm limiter": list(stat(a.accel_slip_mm, f"limiter {main}", "mean")[1:]),
                    "accel_slip_mm hierarchy": list(stat(b.accel_slip_mm, f"hierarchy {main}", "mean")[1:]),
                },
            )
        )
    conds += _region("holds as often and removes >= 90 % of the acceleration slip", wins, others)
    numbers = _judged_numbers({"hierarchy": hi, "limiter": lim})
    numbers["cost"] = {
        "path_error_m_s_mean": float(np.mean(a.path_error_m_s)),
        "path_lag_m_mean": float(np.mean(a.path_lag_m)),
    }
    return _result(CLAIMS["6"], conds, numbers)


# ----------------------------------------------------------------------------- tables (claim 7)
def cell_outputs(weights: FloatArray, centres: FloatArray, areas: FloatArray) -> FloatArray:
    """Each antecedent cell's own output: sum_k w_k a_k z_k / sum_k w_k a_k (NaN where all w are 0)."""
    w = np.asarray(weights, dtype=float)
    d = w @ areas
    n = w @ (areas * centres)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(d > 0, n / np.where(d > 0, d, 1.0), np.nan)


def spearman(a: FloatArray, b: FloatArray) -> float:
    """Rank correlation of two vectors (average ranks for ties); NaN if either is constant."""

    def ranks(x: FloatArray) -> FloatArray:
        order = np.argsort(x, kind="stable")
        r = np.empty(len(x))
        r[order] = np.arange(len(x), dtype=float)
        for v in np.unique(x):  # ties get their average rank
            m = x == v
            if m.sum() > 1:
                r[m] = r[m].mean()
        return r

    ra, rb = ranks(np.asarray(a, float)), ranks(np.asarray(b, float))
    sa, sb = ra.std(), rb.std()
    if sa == 0 or sb == 0:
        return float("nan")
    return float(np.mean((ra - ra.mean()) * (rb - rb.mean())) / (sa * sb))


@dataclass(frozen=True)
class TableComparison:
    title: str
    learned: bool
    rho: FloatArray | None = None
    """(seeds,) rank correlation of the learned cell outputs with the printed ones"""
    rho_start: float | None = None
    """the same for the start of learning (1 when learning started from the printed table)"""
    mean_abs_diff: FloatArray | None = None
    """(seeds,) mean |learned - printed| cell output, in the output's unit"""
    named: list[dict[str, Any]] = field(default_factory=list)
    """the chapter's named cells: printed and learned confidence of the named consequent, largest or not"""
    started_from_printed: bool = False
    rho_uniform: FloatArray | None = None
    """(seeds,) the same for the control: the table learned from uniform confidences (None: no such run)"""
    named_uniform: list[dict[str, Any]] = field(default_factory=list)
    """the named cells in the control's tables"""
    uniform_run: str | None = None
    """the control's run id"""


def _named_text(named: Sequence[dict[str, Any]]) -> str:
    return "; ".join(
        f"{n['cell']} -> {n['then']}: printed {n['printed']:.2f}, learned median {n['median']:.2f}, "
        f"the cell's largest in {_pct(n['largest_fraction'])} of seeds"
        for n in named
    )


def _named_ok(named: Sequence[dict[str, Any]]) -> bool:
    return all(n["median"] >= 0.5 and n["largest_fraction"] >= 0.5 for n in named)


def table_condition(t: TableComparison) -> Condition:
    """Claim 7 for one table, read from the start that knows nothing of the printed table: the control run
    (learned from uniform confidences) if the experiment has one, else the run itself if it did not start from
    the printed table; a table learned only from the printed one has no control and does not count."""
    if not t.learned or t.rho is None:
        return Condition(f"{t.title}: not learned (the experiment names no run that learns it)", None, False)
    rho = float(np.median(t.rho))
    start = f"its start {t.rho_start:.2f}" if t.rho_start is not None and t.rho_start == t.rho_start else ""
    if t.rho_uniform is not None:
        rho_u, named = float(np.median(t.rho_uniform)), t.named_uniform
        other = f"; from the printed table: {rho:.2f}" + (f", {start}" if start else "")
        text = f"{t.title}: learned from uniform confidences (run {t.uniform_run}), the cells rank like the printed "
        text += f"ones, median Spearman rho >= 0.8 ({rho_u:.2f}{other})"
    elif not t.started_from_printed:
        rho_u, named = rho, t.named
        text = f"{t.title}: learned from a start that is not the printed table ({start or 'uniform'}), the cells "
        text += f"rank like the printed ones, median Spearman rho >= 0.8 ({rho_u:.2f})"
    else:
        return Condition(
            f"{t.title}: no control: learning started from the printed table (median rho {rho:.2f}) and no run "
            "learns it from uniform confidences (tables[].uniform_run)",
            rho,
            False,
        )
    if named:
        text += ", and the named cell has a high confidence (median >= 0.5, the cell's largest in >= 50 % of seeds): "
        text += _named_text(named)
    rhos = t.rho_uniform if t.rho_uniform is not None else t.rho
    finite = np.asarray(rhos, dtype=float)[np.isfinite(rhos)]
    iv = {"median rho": list(stat(finite, f"{t.title} rho")[1:])} if finite.size else None
    return Condition(text, rho_u, rho_u >= 0.8 and _named_ok(named), True, iv)


def claim_7(tables: Sequence[TableComparison]) -> dict[str, Any]:
    conds = [table_condition(t) for t in tables]
    numbers = {
        t.title: {
            "learned": t.learned,
            "rho_median": float(np.median(t.rho)) if t.rho is not None else None,
            "rho_min": float(np.min(t.rho)) if t.rho is not None else None,
            "rho_start": t.rho_start,
            "mean_abs_diff_median": float(np.median(t.mean_abs_diff)) if t.mean_abs_diff is not None else None,
            "started_from_printed": t.started_from_printed,
            "named_cells": t.named,
            "uniform_run": t.uniform_run,
            "rho_uniform_median": float(np.median(t.rho_uniform)) if t.rho_uniform is not None else None,
            "rho_uniform_min": float(np.min(t.rho_uniform)) if t.rho_uniform is not None else None,
            "named_cells_uniform": t.named_uniform,
            "verdict_from": "uniform_run"
            if t.rho_uniform is not None
            else ("the run (not started from the printed table)" if not t.started_from_printed else "no control"),
        }
        for t in tables
    }
    return _result(CLAIMS["7"], conds, numbers)


# ----------------------------------------------------------------------------- dispatch
@dataclass(frozen=True)
class RunNeed:
    """What a rule reads of a run: the methods it can be trained with (None: any), whether it is judged
    with an acceleration limiter (a ``limiter`` run, or ``limiter:``; None: either), and the interactions
    its trial must have (the rule reads interaction ``interactions``, counted from 1)."""

    methods: tuple[str, ...] | None = None
    limited: bool | None = False
    interactions: int = 0


ONLINE = ("frozen", "reinforcement", "hybrid")
"""the methods whose trial is a run of interactions with the learner's traces (not supervised, not limiter)"""

CLAIM_NEEDS: dict[str, dict[str, RunNeed]] = {
    "1": {"supervised": RunNeed(("frozen",), interactions=2)},
    "2": {"reinforcement": RunNeed(("reinforcement",), interactions=6)},
    "3": {
        "supervised": RunNeed(("frozen",), interactions=2),
        "reinforcement": RunNeed(("reinforcement",), interactions=2),
        "hybrid": RunNeed(("hybrid",), interactions=2),
    },
    "4": {"no-feedback": RunNeed(), "feedback": RunNeed()},
    "5": {"feedback": RunNeed(), "hierarchy": RunNeed()},
    "6": {"hierarchy": RunNeed(), "limiter": RunNeed(limited=True)},
    "7": {},
}
"""the runs each claim's rule reads, by id in the order of its arguments (claim 7 reads the tables), and
what it reads of them: claim 1 the frozen supervised controller through interaction 2 (the first after
the failure), claim 2 GARIC through interaction 6 (the fifth after), claim 6 the same controllers with
and without the limiter, ..."""

CLAIM_OPTIONAL: dict[str, dict[str, tuple[str, RunNeed]]] = {
    "3": {"supervised-learned": ("learned", RunNeed(("frozen",), interactions=2))},
}
"""runs a claim's rule reads when the experiment has them (by id: the rule's keyword and what it reads):
claim 3's second supervised comparator, the table learned from the hybrid's demonstrations, frozen"""

CLAIM_RUNS: dict[str, tuple[str, ...]] = {c: tuple(needs) for c, needs in CLAIM_NEEDS.items()}
"""the run ids each claim's rule reads, in the order of its arguments (claim 7 reads the tables)"""

RULES: dict[str, Callable[..., dict[str, Any]]] = {
    "1": claim_1,
    "2": claim_2,
    "3": claim_3,
    "4": claim_4,
    "5": claim_5,
    "6": claim_6,
}


def decidable(claim: str, runs: Mapping[str, RunOutcome]) -> bool:
    """``runs`` (by run id) hold every run ``claim``'s rule reads."""
    return all(r in runs for r in CLAIM_RUNS[claim])


def decide(claim: str, runs: Mapping[str, RunOutcome], tables: Sequence[TableComparison] = ()) -> dict[str, Any]:
    """Claim ``claim`` decided by its rule from the runs it reads (by run id, :data:`CLAIM_RUNS`) or,
    claim 7, from ``tables``."""
    if claim == "7":
        return claim_7(tables)
    optional = {kw: runs[r] for r, (kw, _) in CLAIM_OPTIONAL.get(claim, {}).items() if r in runs}
    return RULES[claim](*(runs[r] for r in CLAIM_RUNS[claim]), **optional)


def combine(per_experiment: Mapping[str, Mapping[str, Any]], seeds: Mapping[str, Sequence[int]]) -> dict[str, Any]:
    """One entry per claim: the conditions of every experiment that tests it (``per_experiment``: each
    experiment's :func:`decide` results by claim), one verdict over all, the experiments and their seeds."""
    out: dict[str, Any] = {}
    for claim in sorted({c for d in per_experiment.values() for c in d}, key=int):
        conds, numbers, exps, reading = [], {}, [], None
        for name, d in per_experiment.items():
            if claim in d:
                exps.append(name)
                conds += [
                    Condition(c["text"], c["value"], c["holds"], c["core"], c.get("interval"))
                    for c in d[claim]["conditions"]
                ]
                numbers[name] = d[claim]["numbers"]
                reading = reading or d[claim].get("reading")
        res = _result(CLAIMS[claim], conds, numbers, reading)
        res["experiments"] = exps
        res["seeds"] = sorted({s for e in exps for s in seeds[e]})
        out[claim] = res
    return out
