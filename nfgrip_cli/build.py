"""Specs -> numeric objects: the one place that translates validated files into numpy models."""

from __future__ import annotations

import numpy as np

from .fuzzy import FuzzyNetwork, Partition
from .specs.rulebase import OutputSet, RulebaseSpec, TriangleSet


def partition_from_spec(inp) -> Partition:  # type: ignore[no-untyped-def]
    lo, hi = inp.range
    names = tuple(inp.set_names())
    if all(isinstance(s, str) for s in inp.sets):
        return Partition.even(inp.name, lo, hi, names, inp.unit)
    pts = np.array([s.points for s in inp.sets if isinstance(s, TriangleSet)], dtype=float)
    return Partition.explicit(inp.name, lo, hi, names, pts, inp.shoulders, inp.unit)


def network_from_spec(spec: RulebaseSpec) -> FuzzyNetwork:
    parts = tuple(partition_from_spec(i) for i in spec.inputs)
    out_names = tuple(spec.output.sets)
    centres = np.array(
        [v.centre if isinstance(v, OutputSet) else float(v) for v in spec.output.sets.values()], dtype=float
    )
    widths = [v.width if isinstance(v, OutputSet) else None for v in spec.output.sets.values()]
    areas = np.array([w if w is not None else 1.0 for w in widths], dtype=float)
    shape = tuple(p.size for p in parts)
    P, K = int(np.prod(shape)), len(out_names)
    weights = np.zeros((P, K))
    mask = np.zeros((P, K), dtype=bool)
    index = [{n: j for j, n in enumerate(p.names)} for p in parts]
    col = {n: k for k, n in enumerate(out_names)}
    for rule in spec.rules:
        cell = int(np.ravel_multi_index(tuple(index[i][rule.if_[p.name]] for i, p in enumerate(parts)), shape))
        for cname, conf in rule.then.items():
            weights[cell, col[cname]] = conf
            mask[cell, col[cname]] = True
    rng = None if spec.output.range is None else (float(spec.output.range[0]), float(spec.output.range[1]))
    return FuzzyNetwork(parts, spec.output.name, out_names, centres, areas, weights, mask, rng, spec.output.unit)
