"""Bounded work on any input: every limit of the README's "Limits" section, refused with a clear message.

Inputs that used to hang or exhaust memory run in a child process capped at 1 GiB and 15 s
(``tests/capped.py``), so a regression fails the test instead of taking the machine down.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from capped import run_capped

from nfgrip_cli.errors import SpecError
from nfgrip_cli.specs import load_spec
from nfgrip_cli.specs.loader import MAX_ALIAS_NODES, MAX_DEPTH, MAX_FILE_BYTES, MAX_NODES

HERE = Path(__file__).resolve().parent
MALFORMED = HERE / "malformed"


def load_error(path: Path) -> SpecError:
    with pytest.raises(SpecError) as info:
        load_spec(path)
    return info.value


# --------------------------------------------------------------------------- YAML loader budgets
def test_alias_bomb_is_refused_quickly_in_bounded_memory(tmp_path: Path) -> None:
    # nine levels of nine-fold aliases: 9**9 = 387 million nodes if expanded
    lines = ["kind: rulebase", "name: bomb", "l0: &l0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 10)]
    f = tmp_path / "bomb.yaml"
    f.write_text("\n".join(lines) + "\n")
    assert f.stat().st_size < 600
    r = run_capped("validate", f)
    assert r.returncode == 2, r.stderr
    assert f"{f}:7: aliases expand to more than {MAX_ALIAS_NODES:,} nodes" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_few_aliases_are_fine(tmp_path: Path) -> None:
    f = tmp_path / "rb.yaml"
    f.write_text(
        "kind: rulebase\nname: a\n"
        "inputs:\n  - {name: slip, range: [0, 80], sets: &s [Z, S, L]}\n  - {name: force, range: [0, 9], sets: *s}\n"
        "output: {name: v, sets: {Z: 0, S: 1, L: 2}}\n"
    )
    spec = load_spec(f).spec
    assert spec.inputs[1].set_names() == ["Z", "S", "L"]


@pytest.mark.parametrize(
    "shape",
    ["flow-list", "flow-map", "block-map", "block-list"],
)
def test_deep_nesting_is_refused_with_its_line(tmp_path: Path, shape: str) -> None:
    n = 10_000
    if shape == "flow-list":
        body = "x: " + "[" * n + "]" * n + "\n"
    elif shape == "flow-map":
        body = "x: " + "{a: " * n + "1" + "}" * n + "\n"
    elif shape == "block-map":
        body = "".join(" " * i + f"k{i}:\n" for i in range(800)) + " " * 800 + "v\n"
    else:
        body = "x:\n" + "".join(" " * i + "-\n" for i in range(800)) + " " * 800 + "v\n"
    f = tmp_path / "deep.yaml"
    f.write_text("kind: rulebase\n" + body)
    err = load_error(f)
    assert len(err.problems) == 1 and err.problems[0].line is not None
    assert f"nested deeper than {MAX_DEPTH} levels" in str(err)
    r = run_capped("validate", f)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "nested deeper" in r.stderr


def test_nesting_at_the_limit_is_read(tmp_path: Path) -> None:
    f = tmp_path / "ok.yaml"
    f.write_text("kind: rulebase\nx: " + "[" * (MAX_DEPTH - 2) + "]" * (MAX_DEPTH - 2) + "\n")
    err = load_error(f)  # it parses; what is wrong is the content, not the nesting
    assert "nested deeper" not in str(err) and "unknown key 'x'" in str(err)


def test_too_many_nodes(tmp_path: Path) -> None:
    f = tmp_path / "many.yaml"
    f.write_text("kind: rulebase\nx: [" + ",".join(["1"] * (MAX_NODES + 10)) + "]\n")
    assert f.stat().st_size < MAX_FILE_BYTES
    err = load_error(f)
    assert f"more than {MAX_NODES:,} YAML nodes" in str(err) and err.problems[0].line == 2


def test_file_size_limit_and_endless_device(tmp_path: Path) -> None:
    f = tmp_path / "big.yaml"
    f.write_text("kind: rulebase\n" + "# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    assert "larger than 2 MiB" in str(load_error(f))
    r = run_capped("validate", "/dev/zero")
    assert r.returncode == 2 and "/dev/zero: larger than 2 MiB" in r.stderr


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("kind: rulebase\nname: 2021-13-01\n", "cannot read '2021-13-01'"),
        ("kind: rulebase\nname: " + "9" * 5000 + "\n", "Exceeds the limit (4300 digits)"),
    ],
    ids=["bad-date", "huge-integer"],
)
def test_values_the_constructor_cannot_build(tmp_path: Path, text: str, fragment: str) -> None:
    f = tmp_path / "v.yaml"
    f.write_text(text)
    err = load_error(f)
    assert err.problems[0].line == 2 and fragment in str(err)
