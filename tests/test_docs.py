"""The documentation cannot go stale: the generated pages are what ``docs/generate.py`` writes, and every
console example in README.md and docs/ is what the command prints (``docs/generate.py`` states the
conventions: ``...`` wildcards, ``# exit code N``, ``<!-- console: slow -->``, ``<!-- console: parse-only -->``)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("nfgrip_docs_generate", REPO / "docs" / "generate.py")
assert _spec is not None and _spec.loader is not None
gen = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = gen
_spec.loader.exec_module(gen)

EXAMPLES = gen.examples()


def test_generated_pages_are_up_to_date() -> None:
    """Every ``<!-- generated: ... -->`` block of a reference page is what the generator writes now."""
    stale = []
    for page in gen.pages():
        text = page.read_text()
        if gen.fill(text, gen.render_reference) != text:
            stale.append(str(page.relative_to(REPO)))
    assert not stale, f"stale generated blocks in {stale}: run python docs/generate.py"


def test_every_command_has_a_reference() -> None:
    """Each command (and sub-command) has its --help on some page."""
    blocks = {m.group("what").strip() for page in gen.pages() for m in gen.BLOCK.finditer(page.read_text())}
    leaves = [" ".join(w) for w, _ in gen.command_tree() if not gen._has_subcommands(w)]
    missing = [c for c in leaves if f"help {c}" not in blocks]
    assert not missing, f"commands without a generated --help block: {missing}"


def test_every_file_kind_has_a_reference() -> None:
    from nfgrip_cli.specs import KINDS

    blocks = {m.group("what").strip() for page in gen.pages() for m in gen.BLOCK.finditer(page.read_text())}
    assert not [k for k in KINDS if f"schema {k}" not in blocks]


def test_the_examples_are_found() -> None:
    assert len(EXAMPLES) >= 15
    assert all(ex.commands for ex in EXAMPLES), [ex.name for ex in EXAMPLES if not ex.commands]


@pytest.mark.parametrize(
    ("expected", "actual", "ok"),
    [
        (["a", "b"], ["a", "b"], True),
        (["a", "b"], ["a", "c"], False),
        (["a", "..."], ["a", "b", "c"], True),
        (["a", "..."], ["a"], True),
        (["...", "c"], ["a", "b", "c"], True),
        (["...", "c"], ["a", "b"], False),
        (["in ... s, wrote x"], ["in 1.2 s, wrote x"], True),
        (["in ... s, wrote x"], ["in 1.2 s, wrote y"], False),
        (["kept 15 of 17 trials"], ["kept 15 of 15 trials"], False),
        (["a  "], ["a"], True),
        (["a"], ["a", "b"], False),
    ],
)
def test_matching(expected: list[str], actual: list[str], ok: bool) -> None:
    assert gen.matches(expected, actual) is ok


def test_parse_only_catches_a_wrong_option() -> None:
    assert gen.parse_command("nfgrip reproduce --quick --out report") is None
    assert gen.parse_command("nfgrip study eta-sigma --out x --executor ray") is None
    assert "--no-such" in (gen.parse_command("nfgrip reproduce --no-such 3") or "")
    assert gen.parse_command("nfgrip no-such-command") is not None


def _param(ex):  # type: ignore[no-untyped-def]
    marks = [pytest.mark.slow] if ex.mode == "slow" else []
    return pytest.param(ex, id=ex.name, marks=marks)


@pytest.mark.parametrize("example", [_param(ex) for ex in EXAMPLES])
def test_console_example(example) -> None:  # type: ignore[no-untyped-def]
    """Run the example's commands (parse them, for parse-only ones) and compare what they print."""
    problems = gen.check_example(example)
    assert not problems, "\n".join(problems)


def test_ci_runs_the_readmes_test_command() -> None:
    """The README's second Quickstart command is the one .ci/run runs as "the README's Quickstart test command"."""
    readme = (REPO / "README.md").read_text()
    block = readme.split("## Quickstart", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0].strip().splitlines()
    assert len(block) == 2, block
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    i = next(k for k, line in enumerate(ci) if "README's Quickstart test command" in line)
    assert ci[i + 1].replace(" -q ", " ") == block[1].replace(" -q ", " ")
    assert "mkdocs build --strict" in "\n".join(ci)


def test_results_blocks_from_a_report(tmp_path: Path) -> None:
    report = {
        "quick": True,
        "nfgrip_version": "9.9",
        "code_sha256": "ab" * 32,
        "verdict_rule": "reproduced when every condition holds",
        "claims": {
            "1": {
                "claim": "the supervised controller drops after the failure",
                "verdict": "partly",
                "conditions": [{"text": "held", "holds": True, "core": True}, {"text": "x", "holds": False}],
                "experiments": ["figure-5.10"],
                "seeds": [0, 1, 2, 3],
            }
        },
        "experiments": {
            "figure-5.10": {
                "title": "T",
                "reproduces": "Figure 5.10",
                "seeds": [0, 1, 2, 3],
                "runs": {
                    "s": {
                        "label": "supervised",
                        "method": "frozen",
                        "interactions": 2,
                        "held_per_interaction": [1.0, 0.0],
                        "judged": {"standard": {"held": 1.0, "accel_slip_mm": [1.0, 2.0, None, 4.0]}},
                    }
                },
            }
        },
    }
    blocks = gen.results_blocks(report, tmp_path)
    assert "| 1: the supervised controller drops after the failure | **partly** | 1 of 2 |" in blocks["headline"]
    assert "quick report" in blocks["headline"]
    assert "- holds (core): held" in blocks["conditions"] and "- fails (region): x" in blocks["conditions"]
    assert "| supervised | frozen | 2 interactions | 1.00 0.00 | standard: 100 %, 2.0 mm |" in blocks["experiments"]
    page = "a\n<!-- generated: results headline -->\nold\n<!-- end -->\nb\n"
    assert gen.fill(page, lambda w: blocks["headline"] if w == "results headline" else None).count("**partly**") == 1
