"""A rule base in the FuzzyLite Language (FLL), for fuzzylite (C++, Java) and pyfuzzylite.

The export reproduces nfgrip's inference (:class:`~nfgrip_cli.fuzzy.FuzzyNetwork`) exactly, up to
floating-point rounding:

* inputs: the physical range with ``lock-range: true`` (fuzzylite clips an input value to the range
  when it is set, as nfgrip clips before normalising); each set a ``Triangle`` in physical units
  (``x = lo + u (hi - lo)`` of the engine's normalised points), the shoulders (first and last set
  when ``shoulders`` is true) a ``Ramp`` that is 1 beyond the peak;
* output: one ``Constant`` term per output set (its centre z_k), ``defuzzifier: WeightedAverage``
  and ``aggregation: UnboundedSum`` (fuzzylite 8 sums the activations of the same term with the
  aggregation operator; earlier versions ignore it for weighted defuzzifiers and sum anyway), so
  y = sum F w' z / sum F w';
* rules: one weighted rule per listed consequent with a nonzero confidence, ``if x1 is A and x2 is
  B then y is K with w'``, where w' = w * a_k / max(a) folds the output-set areas into the rule
  weights (it stays in [0, 1]); conjunction ``AlgebraicProduct`` (product AND), activation General;
* when nothing fires fuzzylite's weighted average is NaN; ``default`` is set to the engine's
  ``fallback`` so both give the same value there; an output range, when the rule base has one,
  becomes the output's range with ``lock-range: true`` (applied after the default, as in nfgrip).

Where the output changes abruptly (at the edge of an uncovered cell, or of a cell whose confidences
are all zero) the two can differ at isolated points: nfgrip compares normalised values, fuzzylite
physical ones, and a last-bit difference can decide whether a neighbouring cell fires with a grade of
1e-16 (giving that cell's output) or not at all (giving the fallback).
"""

from __future__ import annotations

import re

import numpy as np

from .. import __version__
from ..errors import InputError
from ..fuzzy import FuzzyNetwork, Partition

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# words with a meaning inside an FLL rule (keywords and fuzzylite's hedges)
_RESERVED = {"if", "is", "and", "or", "then", "with", "not", "any", "extremely", "seldom", "somewhat", "very"}


def _num(x: float) -> str:
    """Shortest text that reads back as exactly ``x`` (repr)."""
    x = float(x)
    if x == 0.0:
        return "0.0"  # also for -0.0
    return repr(x)


def _phys(part: Partition, u: float) -> str:
    """A normalised point in physical units: the shortest number that normalises back to ``u``.

    When no float does exactly (the normalisation rounds), the one that comes closest.
    """
    lo, hi = part.lo, part.hi
    x = lo + float(u) * (hi - lo)
    best, best_err = x, abs((x - lo) / (hi - lo) - u)
    for digits in range(1, 18):
        cand = float(f"{x:.{digits}g}")
        err = abs((cand - lo) / (hi - lo) - u)
        if err == 0.0:
            return _num(cand)
        if err < best_err:
            best, best_err = cand, err
    return _num(best)


def _one_line(text: str) -> str:
    """A description for an FLL ``description:`` line: one line and no ``#`` (a comment there)."""
    return " ".join(text.replace("#", "No.").split())


def _check_names(net: FuzzyNetwork) -> None:
    bad: list[str] = []
    variables = [*net.input_names, net.output_name]
    for v in variables:
        if not _IDENT.match(v) or v.lower() in _RESERVED:
            bad.append(f"variable {v!r}")
    for part in net.inputs:
        bad += [f"set {s!r} of {part.name}" for s in part.names if not _IDENT.match(s) or s.lower() in _RESERVED]
    bad += [f"output set {s!r}" for s in net.output_names if not _IDENT.match(s) or s.lower() in _RESERVED]
    if bad:
        raise InputError(
            "cannot write FLL: names must be identifiers (letters, digits, _; not starting with a digit) "
            f"and not FLL keywords or hedges: {', '.join(bad)}"
        )
    dups = sorted({v for v in variables if variables.count(v) > 1})
    if dups:
        raise InputError(f"cannot write FLL: variable name(s) used twice: {', '.join(dups)}")


def _term(part: Partition, j: int) -> str:
    a, b, c = (float(v) for v in part.points[j])
    last = part.size - 1
    name = part.names[j]
    first_shoulder = part.shoulders and j == 0
    last_shoulder = part.shoulders and j == last
    if first_shoulder and last_shoulder:  # a single set with shoulders: 1 everywhere
        return f"term: {name} Rectangle {_num(part.lo)} {_num(part.hi)}"
    if first_shoulder:  # 1 up to the peak, falling to the right foot
        if c > b:
            return f"term: {name} Ramp {_phys(part, c)} {_phys(part, b)}"
        return f"term: {name} Rectangle {_num(part.lo)} {_phys(part, b)}"
    if last_shoulder:  # rising from the left foot, 1 from the peak on
        if b > a:
            return f"term: {name} Ramp {_phys(part, a)} {_phys(part, b)}"
        return f"term: {name} Rectangle {_phys(part, b)} {_num(part.hi)}"
    return f"term: {name} Triangle {_phys(part, a)} {_phys(part, b)} {_phys(part, c)}"


def _rule_weights(net: FuzzyNetwork) -> np.ndarray:
    """w' = w a_k / max(a) for the listed consequents (0 elsewhere), scaled down further if any is above 1.

    The defuzzifier's ratio sum F w' z / sum F w' does not change under a common factor, so w' gives the
    engine's sum F w a z / sum F w a.
    """
    w = np.where(net.mask, np.asarray(net.weights, dtype=float), 0.0)
    if (w < 0.0).any() or not np.isfinite(w).all():
        raise InputError("cannot write FLL: rule confidences must be finite and nonnegative")
    areas = np.asarray(net.areas, dtype=float)
    if (areas <= 0.0).any() or not np.isfinite(areas).all():
        raise InputError("cannot write FLL: output-set areas must be finite and positive")
    wa = w * (areas / areas.max())[None, :]
    top = float(wa.max()) if wa.size else 0.0
    return wa / top if top > 1.0 else wa


def to_fll(net: FuzzyNetwork, name: str, description: str = "") -> str:
    """The rule base as FLL text that fuzzylite evaluates to the same outputs as ``net.forward``."""
    _check_names(net)
    lines: list[str] = [
        f"# FuzzyLite Language export of the nfgrip rule base {name!r} (nfgrip {__version__}).",
    ]
    if description.strip():
        lines.append(f"# source: {_one_line(description)}")
    lines += [
        "# Same inference as nfgrip: inputs clipped to their ranges, product AND, confidence-weighted",
        "# centre of sums (WeightedAverage of Constant centres; rule weight = confidence x output-set",
        "# area / largest area).  One rule per consequent with a nonzero confidence; a cell with no rule",
        "# (uncovered, or all its confidences 0) adds nothing, and where no rule fires the output is the",
        f"# default, {_num(net.fallback)}, as in nfgrip.",
        f"Engine: {_one_line(name)}",
    ]
    if description.strip():
        lines.append(f"  description: {_one_line(description)}")
    for part in net.inputs:
        lines += [
            f"InputVariable: {part.name}",
            *([f"  description: unit {_one_line(part.unit)}"] if part.unit.strip() else []),
            "  enabled: true",
            f"  range: {_num(part.lo)} {_num(part.hi)}",
            "  lock-range: true",
            *(f"  {_term(part, j)}" for j in range(part.size)),
        ]

    centres = [float(z) for z in net.centres]
    if net.output_range is not None:
        out_lo, out_hi, lock = float(net.output_range[0]), float(net.output_range[1]), "true"
    else:
        finite = [z for z in [*centres, float(net.fallback)] if np.isfinite(z)]
        out_lo, out_hi, lock = min(finite), max(finite), "false"
        if out_lo == out_hi:
            out_lo, out_hi = out_lo - 1.0, out_hi + 1.0
    lines += [
        f"OutputVariable: {net.output_name}",
        *([f"  description: unit {_one_line(net.output_unit)}"] if net.output_unit.strip() else []),
        "  enabled: true",
        f"  range: {_num(out_lo)} {_num(out_hi)}",
        f"  lock-range: {lock}",
        "  aggregation: UnboundedSum",
        "  defuzzifier: WeightedAverage TakagiSugeno",
        f"  default: {'nan' if np.isnan(net.fallback) else _num(net.fallback)}",
        "  lock-previous: false",
        *(f"  term: {k} Constant {_num(z)}" for k, z in zip(net.output_names, centres, strict=True)),
    ]

    weights = _rule_weights(net)
    lines += [
        "RuleBlock: rules",
        "  enabled: true",
        "  conjunction: AlgebraicProduct",
        "  disjunction: none",
        "  implication: none",
        "  activation: General",
    ]
    for cell, labels in enumerate(net.cell_labels()):
        antecedent = " and ".join(f"{v} is {s}" for v, s in zip(net.input_names, labels, strict=True))
        for k in np.nonzero(net.mask[cell])[0]:
            w = float(weights[cell, k])
            if w == 0.0:
                continue
            lines.append(f"  rule: if {antecedent} then {net.output_name} is {net.output_names[k]} with {_num(w)}")
    return "\n".join(lines) + "\n"
