"""Experiment files that ``validate`` must refuse and ``reproduce`` must refuse before any work (nothing in
``--out``): what the claims, figures and tables read, checked with every file the experiment names, each
problem on one line with the file, the line and the field. Names that would reach a terminal as control
characters or rich markup."""

from __future__ import annotations

import re
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from test_cli import REPO, assert_user_error, run

EXPERIMENTS = REPO / "experiments"
LOCATED = re.compile(r"^\S+\.yaml:\d+: \S")
"""a problem's line: the file, its line, the field"""


Edit = tuple[str, str] | Callable[[str], str]


def write_experiment(tmp_path: Path, source: str, *edits: Edit, name: str = "bad.yaml") -> Path:
    """Shipped experiment ``source`` with each edit made ((old, new): every old replaced; or a function
    of the text), where its ``../training`` files resolve."""
    text = (EXPERIMENTS / f"{source}.yaml").read_text()
    for edit in edits:
        if callable(edit):
            text = edit(text)
        else:
            assert edit[0] in text, edit[0]
            text = text.replace(*edit)
    if not (tmp_path / "training").exists():
        shutil.copytree(REPO / "training", tmp_path / "training")
    (tmp_path / "experiments").mkdir(exist_ok=True)
    path = tmp_path / "experiments" / name
    path.write_text(text)
    return path


def assert_refused(tmp_path: Path, path: Path, *fragments: str) -> None:
    """``validate`` and ``reproduce --quick`` exit 2 naming the file, the line, the field; reproduce
    before anything is written; every line of the message is one located problem."""
    r = run("validate", path)
    assert_user_error(r, *fragments)
    assert "0 of 1 file(s) valid" in r.stdout
    lines = r.stderr.strip().splitlines()
    assert lines and all(line.startswith(str(path)) and LOCATED.match(line) for line in lines), r.stderr
    out = tmp_path / "out"
    r = run("reproduce", path, "--quick", "--seeds", "2", "--jobs", "1", "--out", out)
    assert_user_error(r, *fragments)
    assert not out.exists()


RUN_LIMITER = """  - id: limiter
    label: (iv) the learned hierarchy + the limiter learned on it (Table 5.6 to start, its own critic)
    method: limiter
    training: ../training/limiter-standard.yaml
    init: limiter-5.6
    controller_from: hierarchy
    minutes: 45"""
RUN_HIERARCHY = """    init: hierarchy-5.4-5.5
    minutes: 30
"""
FIRST_LIMITER = (
    RUN_HIERARCHY,
    RUN_HIERARCHY
    + """  - id: first
    label: a first limiter
    method: limiter
    training: ../training/limiter-standard.yaml
    init: limiter-5.6
    controller_from: hierarchy
    minutes: 45
""",
)

# (id, shipped experiment, edits, what the message says)
CASES = [
    (
        "named-cells-unknown-variable-and-sets",
        "table-5.1",
        [("named_cells: [{slip: L, force: Z, then: VVL}]", "named_cells: [{slip: XX, bogus: Z, then: QQ}]")],
        [
            "tables[0].named_cells[0]: 'bogus' is not an input of table-5.1-supervised (slip, force)",
            "tables[0].named_cells[0]: slip: 'XX' is not a set of slip",
            "tables[0].named_cells[0]: then: 'QQ' is not an output set of table-5.1-supervised",
            "names no set of force",
        ],
    ),
    (
        "figure-5.10-without-its-run",
        "figure-5.10",
        [("id: supervised", "id: other"), ('claims: ["1"]', "claims: []")],
        [":12: figure: Figure 5.10 draws run 'supervised': not declared"],
    ),
    (
        "figure-5.11-without-its-run",
        "figure-5.11",
        [("id: reinforcement\n", "id: rl\n"), ('claims: ["2"]', "claims: []")],
        ["figure: Figure 5.11 draws run 'reinforcement': not declared"],
    ),
    (
        "figure-5.12-without-its-run",
        "figure-5.12",
        [("id: hybrid", "id: hy"), ('claims: ["3"]', "claims: []")],
        ["figure: Figure 5.12 draws run 'hybrid': not declared"],
    ),
    (
        "figure-5.16-without-conditions",
        "figure-5.16",
        [lambda text: text[: text.index("conditions:")], ('claims: ["4"]', "claims: []")],
        [":12: figure: Figure 5.16 draws the runs on the first condition: declare one"],
    ),
    (
        "claim-3-with-one-interaction",
        "figure-5.12",
        [("interactions: 8", "interactions: 1"), ('figure: "5.12"\n', "")],
        ["runs[0].interactions: claim 3 reads interaction 2 of run 'supervised': it has 1 interaction(s)"],
    ),
    (
        "claim-2-with-three-interactions",
        "figure-5.11",
        [("interactions: 8", "interactions: 3"), ('figure: "5.11"\n', "")],
        ["runs[0].interactions: claim 2 reads interaction 6 of run 'reinforcement': it has 3 interaction(s)"],
    ),
    (
        "table-against-a-printed-table-of-another-shape",
        "table-5.2",
        [("printed: table-5.2", "printed: table-5.3")],
        [
            ":27: tables[0].printed: table-5.3 is slip (5 sets) x force (4 sets) x acceleration (5 sets) -> voltage "
            "(8 sets); run 'no-feedback' learns slip (5 sets) x force (4 sets) -> voltage (8 sets)",
            ":27: tables[0].printed: table-5.3 is slip (5 sets) x force (4 sets) x acceleration (5 sets) -> voltage "
            "(8 sets); run 'no-feedback-uniform' learns slip (5 sets) x force (4 sets) -> voltage (8 sets)",
        ],
    ),
    (
        "a-control-that-is-no-run",
        "table-5.2",
        [("uniform_run: no-feedback-uniform", "uniform_run: nope")],
        ["tables[0].uniform_run: 'nope' is not a run id of this file"],
    ),
    (
        "a-control-that-starts-from-the-printed-table",
        "table-5.2",
        [("    start: uniform\n", "")],
        ["tables[0].uniform_run: run 'no-feedback-uniform' does not learn from uniform confidences"],
    ),
    (
        "a-start-on-a-supervised-run",
        "table-5.1",
        [("    method: supervised\n", "    method: supervised\n    start: uniform\n")],
        ["runs[0].start: a supervised run takes no start: it starts uniform"],
    ),
    (
        "claim-3-s-learned-table-not-learned",
        "figure-5.12",
        [("    controller_from: supervised-learning\n", "")],
        ["runs[2].controller_from: claim 3 reads run 'supervised-learned' as the table supervised learning learned"],
    ),
    (
        "a-frozen-run-from-a-run-that-is-not-earlier",
        "figure-5.12",
        [("controller_from: supervised-learning", "controller_from: hybrid")],
        ["runs[2].controller_from: 'hybrid' is not an earlier run's id"],
    ),
    (
        "part-b-of-a-flat-rule-base",
        "table-5.2",
        [("    run: no-feedback", "    run: no-feedback\n    part: b")],
        ["tables[0].part: run 'no-feedback' learns one rule base", "it has no subnetwork b"],
    ),
    (
        "a-hierarchy-table-without-part",
        "table-5.4",
        [("    part: a\n", "")],
        ["tables[0]: run 'hierarchy' learns a hierarchy: give part: a or b"],
    ),
    (
        "printed-table-missing",
        "table-5.2",
        [("printed: table-5.2", "printed: no-such-table")],
        [":27: tables[0].printed: no-such-table: no such file"],
    ),
    (
        "printed-table-not-a-rule-base",
        "table-5.2",
        [("printed: table-5.2", "printed: ../training/hierarchy-standard.yaml")],
        ["tables[0].printed: ", "expected a rulebase file, got kind 'training'"],
    ),
    (
        "controller-from-a-limiter-run",
        "table-5.6",
        [
            FIRST_LIMITER,
            ("controller_from: hierarchy\n    minutes: 45\ntables", "controller_from: first\n    minutes: 45\ntables"),
        ],
        ["runs[3].controller_from: 'first' is a limiter run: controller (1) is a voltage controller"],
    ),
    (
        "limiter-that-is-a-voltage-rule-base",
        "figure-5.23",
        [("limiter: table-5.6", "limiter: table-5.2")],
        [":31: runs[2].limiter: ", "cannot be used as an acceleration limiter: its output is in 'V'"],
    ),
    (
        "claim-6-without-a-limiter",
        "figure-5.23",
        [
            (
                RUN_LIMITER,
                RUN_LIMITER.replace("method: limiter", "method: reinforcement")
                .replace("../training/limiter-standard.yaml", "../training/hierarchy-standard.yaml")
                .replace("init: limiter-5.6\n    controller_from: hierarchy", "init: hierarchy-5.4-5.5"),
            )
        ],
        ["runs[1]: claim 6 reads run 'limiter' judged with an acceleration limiter", "it has none"],
    ),
    (
        "claim-1-from-a-run-that-learns",
        "figure-5.10",
        [("method: frozen", "method: reinforcement")],
        ["runs[0].method: claim 1 reads run 'supervised' as method frozen, not reinforcement"],
    ),
    (
        "same-as-a-run-of-another-method",
        "figure-5.23",
        [("    method: reinforcement\n    same_as: hierarchy", "    method: hybrid\n    same_as: hierarchy")],
        ["runs[2].method: method hybrid, but run 'hierarchy', whose controllers it judges, is method reinforcement"],
    ),
    (
        "same-as-with-its-own-init",
        "figure-5.23",
        [("    same_as: hierarchy\n", "    same_as: hierarchy\n    init: table-5.2\n")],
        ["runs[2].init: a same_as run does not train: no init"],
    ),
    (
        "supervised-run-with-interactions",
        "table-5.1",
        [("    method: supervised\n", "    method: supervised\n    interactions: 5\n")],
        ["runs[0].interactions: a supervised run learns from the operator's demonstrations: no interactions"],
    ),
    (
        "condition-varying-what-the-scenario-lacks",
        "figure-5.10",
        [
            (
                "{name: standard (no fault), scenario: standard}",
                "{name: standard (no fault), scenario: standard, fault_gain: 3}",
            )
        ],
        [":24: conditions[1].fault_gain: the scenario 'standard' has no gain faults to vary"],
    ),
    (
        "condition-that-makes-the-scenario-invalid",
        "figure-5.10",
        [("pulses_shift_s: 1.0", "pulses_shift_s: -60")],
        [
            ":28: conditions[5].pulses_shift_s: the varied scenario 'sensor-failure' is invalid: "
            "disturbances.pulses[0].start_s: Input should be greater than or equal to 0 (got -57.0)"
        ],
    ),
    (
        "condition-shorter-than-the-lift-off",
        "figure-5.10",
        [("duration_s: 12.0, mass_kg: 0.21", "duration_s: 0.5, mass_kg: 0.21")],
        ["conditions[4].duration_s: the varied scenario 'sensor-failure' is invalid: liftoff_s: lift-off at 1.0 s"],
    ),
    (
        "hybrid-from-a-hierarchy",
        "figure-5.12",
        [lambda text: "init: hierarchy-5.4-5.5".join(text.rsplit("init: table-5.1-supervised", 1))],  # the hybrid
        [":47: runs[4].init: hierarchy-5.4-5.5: hybrid learning starts from a rule base, not a hierarchy"],
    ),
    (
        "training-file-of-another-kind",
        "figure-5.12",
        [("training: ../training/reinforcement-eligibility.yaml", "training: figure-5.10.yaml")],
        ["runs[0].training: ", "expected a training file, got kind 'experiment'"],
    ),
    (
        "condition-scenario-missing",
        "figure-5.12",
        [("{name: standard (no fault), scenario: standard}", "{name: standard (no fault), scenario: no-such}")],
        [":53: conditions[1].scenario: no-such: no such file, and no shipped scenario of that name"],
    ),
    (
        "minutes-of-too-many-interactions",
        "table-5.2",
        [("../training/hierarchy-standard.yaml", "../training/short.yaml"), ("minutes: 20", "minutes: 600")],
        ["runs[0].minutes: ", "simulated minutes", "of 0.01 s interactions are", "above the limit of 100,000"],
    ),
]


@pytest.mark.parametrize(("source", "edits", "fragments"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_an_experiment_reproduce_cannot_run_is_refused_by_validate_and_before_any_work(
    tmp_path: Path, source: str, edits: list[Edit], fragments: list[str]
) -> None:
    path = write_experiment(tmp_path, source, *edits)
    standard = (tmp_path / "training" / "hierarchy-standard.yaml").read_text()
    short = re.sub(r"interaction_s: [0-9.]+", "interaction_s: 0.01", standard)
    assert short != standard
    (tmp_path / "training" / "short.yaml").write_text(short)  # 0.01 s interactions
    shutil.copy(EXPERIMENTS / "figure-5.10.yaml", tmp_path / "experiments")
    assert_refused(tmp_path, path, *fragments)


def test_reproduce_seed_is_bounded_as_the_files_seed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    r = run("reproduce", "table-5.1", "--quick", "--seed", str(2**32), "--out", out)
    assert r.exit_code == 2 and "--seed" in r.stderr and not out.exists()
