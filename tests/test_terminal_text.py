"""What reaches a terminal from a user: names with control or bidirectional characters are refused at load
in every kind (file, line, field); anything else user-given is shown escaped; rich markup in names is
printed as text; an empty path is not the current folder."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from test_cli import REPO, assert_user_error, run, runner

from nfgrip_cli.cli import app

ESC, RLO = "\x1b", "\u202e"


def _shipped(tmp_path: Path, rel: str, old: str, new: str) -> Path:
    """Shipped file ``rel`` with ``old`` replaced by ``new`` (YAML text), copied where its relative names
    resolve."""
    src = REPO / rel
    text = src.read_text()
    assert old in text, old
    folder = tmp_path / src.parent.name
    if not folder.exists():
        shutil.copytree(src.parent, folder)
    if (REPO / "training").is_dir() and not (tmp_path / "training").exists():
        shutil.copytree(REPO / "training", tmp_path / "training")
    out = folder / f"bad-{src.name}"
    out.write_text(text.replace(old, new))
    return out


# (id, shipped file, old, new (a YAML double-quoted escape), field, line, the character)
NAMES = [
    ("rulebase-name", "rulebases/table-5.2.yaml", "name: table-5.2", 'name: "table\\e[2J"', "name", 2, "U+001B"),
    (
        "input-name",
        "rulebases/table-5.2.yaml",
        "{name: force,",
        '{name: "for\\u202ece",',
        "inputs[1].name",
        7,
        "U+202E",
    ),
    ("input-unit", "rulebases/table-5.2.yaml", "unit: mm/s", 'unit: "mm/s\\e[8m"', "inputs[0].unit", 6, "U+001B"),
    ("output-set", "rulebases/table-5.2.yaml", "VVL: 5.0", '"VV\\u202eL": 5.0', "output.sets", 11, "U+202E"),
    (
        "input-set",
        "rulebases/table-5.2.yaml",
        "sets: [Z, S, M, L]",
        'sets: [Z, "S\\u2066", M, L]',
        "inputs[1].sets",
        7,
        "U+2066",
    ),
    ("scenario-name", "scenarios/standard.yaml", "name: standard", 'name: "std\\u202e"', "name", 2, "U+202E"),
    (
        "hierarchy-name",
        "controllers/hierarchy-5.4-5.5.yaml",
        "name: hierarchy-5.4-5.5",
        'name: "h\\x9b31m"',
        "name",
        2,
        "U+009B",
    ),
    (
        "training-name",
        "training/hierarchy-standard.yaml",
        "name: hierarchy-standard",
        'name: "a\\nb"',
        "name",
        2,
        "line break",
    ),
    ("mdp-name", "mdp/mdp-gripper.yaml", "name: mdp-gripper", 'name: "m\\e]0;title\\a"', "name", 2, "U+001B"),
    ("sweep-name", "sweeps/friction-mass.yaml", "name: friction-mass", 'name: "s\\r"', "name", 2, "line break"),
    (
        "condition-name",
        "experiments/figure-5.10.yaml",
        "{name: standard (no fault),",
        '{name: "standard\\u202e (no fault)",',
        "conditions[1].name",
        24,
        "U+202E",
    ),
    (
        "run-label",
        "experiments/figure-5.10.yaml",
        "label: supervised (Table 5.1 (i), frozen)",
        'label: "supervised\\e[1A"',
        "runs[0].label",
        16,
        "U+001B",
    ),
    ("experiment-title", "experiments/table-5.2.yaml", 'title: "The', 'title: "\\u200fThe', "title", 3, "U+200F"),
]


@pytest.mark.parametrize(
    ("rel", "old", "new", "loc", "line", "char"), [n[1:] for n in NAMES], ids=[n[0] for n in NAMES]
)
def test_a_name_with_a_control_or_bidi_character_is_refused_at_load(
    tmp_path: Path, rel: str, old: str, new: str, loc: str, line: int, char: str
) -> None:
    path = _shipped(tmp_path, rel, old, new)
    r = run("validate", path)
    assert_user_error(r, f"{path}:{line}: {loc}", char)
    assert ESC not in r.stderr + r.stdout and RLO not in r.stderr + r.stdout
    assert all(ord(c) >= 32 or c == "\n" for c in r.stderr), repr(r.stderr)  # shown escaped, never raw


def test_simulate_refuses_names_that_would_reach_the_terminal_raw(tmp_path: Path) -> None:
    scenario = _shipped(tmp_path, "scenarios/standard.yaml", "name: standard", 'name: "std\\e[31mred"')
    rulebase = _shipped(tmp_path, "rulebases/table-5.2.yaml", "name: table-5.2", 'name: "rb\\u202ex"')
    for args in (["-s", scenario], ["-r", rulebase]):
        r = run("simulate", *args)
        assert_user_error(r, ":2: name: contains U+")
        assert ESC not in r.stdout + r.stderr and RLO not in r.stdout + r.stderr


def test_a_user_given_path_is_shown_escaped(tmp_path: Path) -> None:
    r = run("validate", tmp_path / f"no{ESC}[31msuch{RLO}.yaml")
    assert_user_error(r, "no\\x1b[31msuch\\u202e.yaml", "no such file")
    assert ESC not in r.stderr and RLO not in r.stderr
    r = run("simulate", "-s", f"std{ESC}[2J")
    assert_user_error(r, "std\\x1b[2J: no such file")
    assert ESC not in r.stderr


def test_printable_escapes_exactly_the_unsafe_characters() -> None:
    from nfgrip_cli.errors import printable

    assert printable("slip L, force Z -> VVL (0.9) µ ° ± é 日本") == "slip L, force Z -> VVL (0.9) µ ° ± é 日本"
    assert printable(f"a{ESC}[31mb{RLO}c\td\ne") == "a\\x1b[31mb\\u202ec\\td\ne"
    assert printable("a\nb", keep="") == "a\\nb"
    assert printable("\u2028\u200b\x7f\x85") == "\\u2028\\u200b\\x7f\\x85"


@pytest.mark.parametrize(
    "args",
    [
        ["reproduce", "figure-5.10", "--quick", "--out", ""],
        ["calibrate", "--out", ""],
        ["sweep", "friction-mass", "--out", ""],
        ["simulate", "--trace", ""],
        ["train", "--out", ""],
        ["eval", "table-5.2", "--csv", "", "--out", "x.csv"],
        ["validate", ""],
    ],
    ids=lambda a: f"{a[0]}{'-' + a[-2] if len(a) > 2 else ''}",
)
def test_an_empty_path_is_refused_not_taken_for_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    r = run(*args)
    assert r.exit_code == 2, (r.stdout, r.stderr)
    assert "an empty path" in r.stderr
    assert not any(tmp_path.iterdir())  # nothing written in the current folder


@pytest.mark.slow
def test_markup_in_names_is_printed_as_text_by_reproduce(tmp_path: Path) -> None:
    """``[/red]`` in an experiment's name or a run's label is no MarkupError (in the summary table; in the
    progress bar, drawn as on a terminal on the rerun from the cache), and ``[bold red]...[/]`` is shown,
    not applied."""
    (tmp_path / "tiny.yaml").write_text(
        "kind: experiment\n"
        'name: "[/red][b]x[/]"\n'
        "title: markup in names\n"
        "reproduces: nothing\n"
        "quote: none\n"
        'claims: ["7"]\n'
        "seeds: 1\n"
        "runs:\n"
        '  - {id: r, label: "[/red]frozen [bold red]PWN[/]", method: frozen, init: table-5.1-supervised,\n'
        "     scenario: standard, interactions: 1}\n"
        "tables:\n"
        '  - {title: "[/]t", printed: table-5.1-supervised, run: r}\n'
    )
    out = tmp_path / "out"
    args = ["reproduce", str(tmp_path / "tiny.yaml"), "--quick", "--seeds", "1", "--jobs", "1", "--out", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, (r.stdout, r.stderr, r.exception)
    assert "[/red][b]x[/]" in r.stdout  # the summary table shows the name as written
    r = runner.invoke(app, args, env={"TTY_COMPATIBLE": "1", "COLUMNS": "200"})  # rich draws the progress bar
    assert r.exit_code == 0, (r.stdout, r.stderr, r.exception)
    assert "cached: [/red][b]x[/]: [/red]frozen [bold red]PWN[/]" in r.stderr
    assert "[/red][b]x[/]" in r.stdout


def test_the_summary_table_shows_markup_in_experiment_names_as_text(capsys: pytest.CaptureFixture[str]) -> None:
    from nfgrip_cli.cli.reproduce import _print_summary

    claim = {"verdict": "partly", "conditions": [{"holds": True}], "experiments": ["[/r]a", "[b]P[/]"]}
    _print_summary({"claims": {"7": claim}}, quick=True)
    shown = capsys.readouterr().out
    assert "[/r]a, [b]P[/]" in shown
