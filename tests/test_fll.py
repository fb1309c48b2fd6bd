"""`nfgrip export fll`: the structure of the FuzzyLite Language text, and the output file.

No fuzzylite here (that is ``test_fll_peer.py``): the text is parsed with a few lines of Python and
checked against the rule base: one weighted rule per listed nonzero consequent, every set as a term,
physical ranges, the defaults that make fuzzylite's inference equal nfgrip's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from nfgrip_cli.build import network_from_spec
from nfgrip_cli.cli import app
from nfgrip_cli.errors import InputError
from nfgrip_cli.report.fll import to_fll
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.rulebase import OutputSet

RULEBASES = Path(__file__).resolve().parent.parent / "rulebases"
SHIPPED = sorted(p.stem for p in RULEBASES.glob("*.yaml"))
runner = CliRunner()


def parse(text: str) -> dict[str, dict[str, object]]:
    """Components by name -> {key: value or list of values}; comments dropped."""
    blocks: dict[str, dict[str, object]] = {}
    current: dict[str, object] | None = None
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].rstrip()
        if not line:
            continue
        key, _, value = line.strip().partition(":")
        value = value.strip()
        if not line.startswith(" "):
            current = {"kind": key, "name": value}
            blocks[f"{key}:{value}"] = current
            continue
        assert current is not None, f"property before any component: {raw!r}"
        if key in ("term", "rule"):
            current.setdefault(key + "s", [])
            current[key + "s"].append(value)  # type: ignore[attr-defined]
        else:
            assert key not in current, f"{key} given twice in {current['name']}"
            current[key] = value
    return blocks


def export(path: str) -> str:
    result = runner.invoke(app, ["export", "fll", path])
    assert result.exit_code == 0, result.stderr
    return result.stdout


@pytest.mark.parametrize("name", SHIPPED)
def test_structure_matches_the_rulebase(name: str) -> None:
    path = RULEBASES / f"{name}.yaml"
    spec = load_spec(path, expect="rulebase").spec
    text = export(str(path))
    assert text.startswith("# "), "comment header first"
    header = [line for line in text.splitlines() if line.startswith("#")]
    assert any("nfgrip" in line for line in header)
    assert any(spec.source in line for line in header)
    blocks = parse(text)
    assert blocks[f"Engine:{spec.name}"]["description"] == spec.source

    for inp in spec.inputs:
        iv = blocks[f"InputVariable:{inp.name}"]
        lo, hi = (float(v) for v in str(iv["range"]).split())
        assert (lo, hi) == tuple(inp.range)
        assert iv["lock-range"] == "true"
        terms = iv["terms"]
        assert isinstance(terms, list) and [t.split()[0] for t in terms] == inp.set_names()
        kinds = [t.split()[1] for t in terms]
        if len(kinds) > 1:
            assert kinds[0] == kinds[-1] == "Ramp" and set(kinds[1:-1]) <= {"Triangle"}
        for t in terms:  # every parameter inside or at a foot just outside the range, in physical units
            for v in t.split()[2:]:
                assert lo - (hi - lo) <= float(v) <= hi + (hi - lo)

    ov = blocks[f"OutputVariable:{spec.output.name}"]
    assert ov["defuzzifier"] == "WeightedAverage TakagiSugeno"
    assert ov["aggregation"] == "UnboundedSum"
    assert float(str(ov["default"])) == 0.0
    out_terms = ov["terms"]
    assert isinstance(out_terms, list) and len(out_terms) == len(spec.output.sets)
    for t, (k, centre) in zip(out_terms, spec.output.sets.items(), strict=True):
        tname, kind, value = t.split()
        z = centre.centre if isinstance(centre, OutputSet) else centre
        assert (tname, kind, float(value)) == (k, "Constant", float(z))

    (rb,) = [b for b in blocks.values() if b["kind"] == "RuleBlock"]
    assert rb["conjunction"] == "AlgebraicProduct"
    assert rb["activation"] == "General"
    rules = rb["rules"]
    assert isinstance(rules, list)
    expected = []
    for rule in spec.rules:
        antecedent = " and ".join(f"{i.name} is {rule.if_[i.name]}" for i in spec.inputs)
        for cname, conf in rule.then.items():
            if conf > 0:
                expected.append((antecedent, cname, conf))
    assert len(rules) == len(expected) == sum(1 for r in spec.rules for c in r.then.values() if c > 0)
    got = []
    for r in rules:
        assert r.startswith("if ") and " with " in r
        body, _, weight = r.partition(" with ")
        antecedent, _, consequent = body[3:].partition(" then ")
        var, is_, cname = consequent.split()
        assert (var, is_) == (spec.output.name, "is")
        got.append((antecedent, cname, float(weight)))
    # equal areas: the weights are the confidences themselves, in cell order
    assert sorted(got) == sorted(expected)


def test_every_consequent_listed_and_zero_omitted() -> None:
    path = RULEBASES / "table-5.1-supervised.yaml"
    rules = [line for line in export(str(path)).splitlines() if line.strip().startswith("rule:")]
    # Z,Z lists L 0.0, VL 0.1, VVL 0.9: the zero is left out
    zz = [r for r in rules if "if slip is Z and force is Z then" in r]
    assert [r.split(" is ")[-1] for r in zz] == ["VL with 0.1", "VVL with 0.9"]


def test_numbers_round_trip_exactly(tmp_path: Path) -> None:
    """Awkward confidences and ranges come back to the last bit (repr), set points to the engine's."""
    path = tmp_path / "odd.yaml"
    path.write_text(
        "kind: rulebase\nname: odd\n"
        "inputs:\n  - {name: x, range: [-0.1, 0.7], sets: [A, B, C]}\n"
        "output:\n  name: y\n  sets: {P: 0.1, Q: 0.30000000000000004}\n"
        "rules:\n"
        "  - if: {x: A}\n    then: {P: 0.123456789012345, Q: 0.876543210987655}\n"
        "  - if: {x: B}\n    then: {P: 1.0}\n"
        "  - if: {x: C}\n    then: {Q: 0.3333333333333333}\n",
        encoding="utf-8",
    )
    text = export(str(path))
    assert "with 0.123456789012345" in text and "with 0.3333333333333333" in text
    assert "term: Q Constant 0.30000000000000004" in text
    net = network_from_spec(load_spec(path, expect="rulebase").spec)
    terms = parse(text)["InputVariable:x"]["terms"]
    assert isinstance(terms, list)
    part = net.inputs[0]
    for t, pts in zip(terms, part.points, strict=True):
        values = [float(v) for v in t.split()[2:]]
        normalised = [(v - part.lo) / (part.hi - part.lo) for v in values]
        # every written point normalises back to one of the engine's points of that set (to the last bit
        # where a float that does exists)
        assert all(any(abs(u - p) <= 2e-16 for p in pts) for u in normalised), (t, pts)


def test_areas_are_folded_into_the_weights(tmp_path: Path) -> None:
    path = tmp_path / "widths.yaml"
    path.write_text(
        "kind: rulebase\nname: widths\n"
        "inputs:\n  - {name: x, range: [0, 1], sets: [A, B]}\n"
        "output:\n  name: y\n  sets: {P: {centre: 0, width: 0.5}, Q: {centre: 1, width: 2}}\n"
        "rules:\n  - if: {x: A}\n    then: {P: 0.6, Q: 0.4}\n  - if: {x: B}\n    then: {Q: 1.0}\n",
        encoding="utf-8",
    )
    rules = [line.strip() for line in export(str(path)).splitlines() if line.strip().startswith("rule:")]
    assert rules == [
        "rule: if x is A then y is P with 0.15",  # 0.6 * 0.5 / 2
        "rule: if x is A then y is Q with 0.4",
        "rule: if x is B then y is Q with 1.0",
    ]


def test_weights_above_one_are_scaled_down_together() -> None:
    net = network_from_spec(load_spec(RULEBASES / "table-5.5.yaml", expect="rulebase").spec)
    w = np.where(net.mask, net.weights * 3.0, 0.0)  # the ratio of the defuzzifier does not change
    text = to_fll(net.with_weights(w), name="scaled")
    weights = [float(line.rsplit(" ", 1)[1]) for line in text.splitlines() if line.strip().startswith("rule:")]
    assert max(weights) == 1.0 and min(weights) > 0.0
    top = float(w.max())
    listed = sorted(float(v) / top for v in w[w > 0])
    assert np.allclose(sorted(weights), listed, rtol=0, atol=1e-15)


def test_names_that_fll_cannot_read_are_refused() -> None:
    net = network_from_spec(load_spec(RULEBASES / "table-5.5.yaml", expect="rulebase").spec)
    from dataclasses import replace

    bad = replace(net, output_name="per cent")
    with pytest.raises(InputError, match="per cent"):
        to_fll(bad, name="x")
    with pytest.raises(InputError, match="'is'"):
        to_fll(replace(net, output_names=("Z", "S", "is", "L")), name="x")


def test_out_writes_the_file_atomically(tmp_path: Path) -> None:
    target = tmp_path / "supervised.fll"
    target.write_text("old content\n", encoding="utf-8")
    result = runner.invoke(app, ["export", "fll", "table-5.1-supervised", "--out", str(target)])
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    assert f"wrote {target}" in result.stderr
    assert target.read_text(encoding="utf-8") == export("table-5.1-supervised")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["supervised.fll"], "no temporary file left"


def test_out_refuses_to_overwrite_the_rulebase(tmp_path: Path) -> None:
    rb = tmp_path / "mine.yaml"
    original = (RULEBASES / "table-5.2.yaml").read_text(encoding="utf-8")
    rb.write_text(original, encoding="utf-8")
    result = runner.invoke(app, ["export", "fll", str(rb), "--out", str(rb)])
    assert result.exit_code == 2
    assert "refusing to overwrite" in result.stderr
    assert rb.read_text(encoding="utf-8") == original
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.yaml"]


def test_out_into_a_missing_folder_is_an_error(tmp_path: Path) -> None:
    result = runner.invoke(app, ["export", "fll", "table-5.2", "--out", str(tmp_path / "no" / "x.fll")])
    assert result.exit_code == 2
    assert "does not exist" in result.stderr


def test_shoulder_ramps_and_explicit_triangles_in_physical_units() -> None:
    blocks = parse(export("table-5.6"))
    terms = blocks["InputVariable:voltage"]["terms"]
    assert terms == [
        "NVS Ramp 0.0 -0.75",
        "Z Triangle -0.75 0.0 0.75",
        "VS Triangle 0.0 0.75 1.5",
        "S Triangle 0.75 1.5 2.7",
        "M Triangle 1.5 2.7 3.9",
        "L Triangle 2.7 3.9 4.45",
        "VL Triangle 3.9 4.45 5.0",
        "VVL Ramp 4.45 5.0",
    ]
    force = blocks["InputVariable:force"]["terms"]
    assert isinstance(force, list)
    first = force[0]
    start, end = (float(v) for v in first.split()[2:])
    assert end == 0.0 and math.isclose(start, 2500 / 3)
