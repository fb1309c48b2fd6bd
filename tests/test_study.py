"""`nfgrip study`: the file kind and its checks before any work, the CSVs against the jobs run directly, the
cache (a rerun computes nothing, a changed cell reruns alone), seed blocks, the selection rule, the
bootstrap against a naive reference, the healthy phase of the protocol, and Ray against the local pool."""

from __future__ import annotations

import csv
import io
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nfgrip_cli.errors import SpecError
from nfgrip_cli.repro.study import Cell, plan_study
from nfgrip_cli.repro.study_results import bootstrap, select
from nfgrip_cli.specs import load_spec
from tests.test_cli import assert_user_error, run

ROOT = Path(__file__).resolve().parents[1]

TINY = """\
kind: study
name: tiny
base: {{experiment: {root}/experiments/figure-5.11.yaml, run: reinforcement}}
set:
  reinforcement.interactions: 2
  reinforcement.interaction_s: 2.0
grid:
  - field: reinforcement.eta
    values: [0.1, 0.3]
seeds: {seeds}
seed_block: {block}
conditions:
  - {{name: standard, scenario: standard, duration_s: 2.0}}
{extra}"""


def _study(tmp: Path, name: str = "tiny.yaml", seeds: int = 2, block: int = 2, extra: str = "") -> Path:
    p = tmp / name
    p.write_text(TINY.format(root=ROOT, seeds=seeds, block=block, extra=textwrap.dedent(extra)))
    return p


def _csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _computed(stderr: str) -> int:
    last = [ln for ln in stderr.splitlines() if " computed, " in ln][-1]
    return int(last.split(": ", 1)[1].split(" computed")[0])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    tmp = tmp_path_factory.mktemp("study")
    f = _study(tmp)
    r = run("study", f, "--out", tmp / "out", "--jobs", "1")
    assert r.exit_code == 0, r.output
    return f, tmp / "out", r.stderr


def test_study_writes_rows_summary_figure_and_readme(tiny_run: tuple[Path, Path, str]) -> None:
    _, out, stderr = tiny_run
    rows = _csv(out / "study.csv")
    assert [(r["reinforcement.eta"], r["seed"]) for r in rows] == [
        ("0.1", "0"),
        ("0.1", "1"),
        ("0.3", "0"),
        ("0.3", "1"),
    ]
    assert {
        "held_1",
        "held_2",
        "held_fraction",
        "first_held",
        "diverged",
        "standard: held",
        "standard: slip_mm",
    } <= set(rows[0])
    for r in rows:
        assert r["held_1"] in ("0.0", "1.0") and r["held_2"] in ("0.0", "1.0")
        assert float(r["held_fraction"]) == (float(r["held_1"]) + float(r["held_2"])) / 2
    summ = _csv(out / "summary.csv")
    assert [s["reinforcement.eta"] for s in summ] == ["0.1", "0.3"] and all(s["n"] == "2" for s in summ)
    for s in summ:
        assert float(s["held_fraction.mean_lo"]) <= float(s["held_fraction.mean"]) <= float(s["held_fraction.mean_hi"])
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (out / "README.md").read_text()
    assert "held_fraction: mean [95 % interval]" in text and "figure.png" in text
    assert _computed(stderr) == 4  # 2 cells x (one training, one judging)
    # not a terminal: one line per finished job, with the time elapsed
    lines = [ln for ln in stderr.splitlines() if ln.startswith("[")]
    assert [ln.split("]")[0] for ln in lines] == ["[1/4", "[2/4", "[3/4", "[4/4"] and "elapsed" in lines[-1]


def test_rows_are_the_jobs_numbers(tiny_run: tuple[Path, Path, str]) -> None:
    """study.csv against the training and judging jobs run directly (not through the cache)."""
    from nfgrip_cli.repro.jobs import run_judge, run_train

    f, out, _ = tiny_run
    sp = plan_study(load_spec(f))
    rows = _csv(out / "study.csv")
    b = next(b for b in sp.blocks if b.cell == 1)
    train = run_train(sp.train[b.train_key])
    assert b.judge_key is not None
    judged = run_judge(sp.judge[b.judge_key], train)
    for j, seed in enumerate(b.seeds):
        row = next(r for r in rows if r["reinforcement.eta"] == "0.3" and r["seed"] == str(seed))
        assert float(row["held_1"]) == float(train[0]["held"][0, j] > 0.5)
        assert float(row["held_2"]) == float(train[0]["held"][1, j] > 0.5)
        assert float(row["standard: slip_mm"]) == pytest.approx(judged[0]["c0_total_slip_mm"][j], rel=1e-12)


def test_rerun_computes_nothing_and_a_changed_cell_reruns_alone(
    tiny_run: tuple[Path, Path, str], tmp_path: Path
) -> None:
    import shutil

    f, out, _ = tiny_run
    mine = tmp_path / "out"
    shutil.copytree(out, mine)
    before = {n: (mine / n).read_bytes() for n in ("study.csv", "summary.csv")}
    r = run("study", f, "--out", mine, "--jobs", "1", "--quiet")
    assert r.exit_code == 0, r.output
    assert _computed(r.stderr) == 0 and not [ln for ln in r.stderr.splitlines() if ln.startswith("[")]
    assert {n: (mine / n).read_bytes() for n in before} == before
    g = _study(tmp_path, "changed.yaml")
    g.write_text(g.read_text().replace("[0.1, 0.3]", "[0.1, 0.5]"))
    r = run("study", g, "--out", mine, "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert _computed(r.stderr) == 2  # the new cell's training and judging; eta 0.1 from the cache
    rows = _csv(mine / "study.csv")
    assert [r["held_1"] for r in rows[:2]] == [r["held_1"] for r in _csv(out / "study.csv")[:2]]


def test_a_learners_numbers_do_not_depend_on_its_seed_block(tiny_run: tuple[Path, Path, str], tmp_path: Path) -> None:
    _, out, _ = tiny_run
    f = _study(tmp_path, block=1)
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "o" / "study.csv").read_bytes() == (out / "study.csv").read_bytes()


def test_selection_is_made_on_its_seeds_and_rerun_on_fresh_ones(tmp_path: Path) -> None:
    f = _study(
        tmp_path,
        seeds=2,
        block=2,
        extra="select: {metric: 'standard: slip_mm', goal: min, seeds: 1, fresh: {seed: 50, seeds: 2}}\n",
    )
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    rows = _csv(tmp_path / "o" / "study.csv")
    seed0 = {r["reinforcement.eta"]: float(r["standard: slip_mm"]) for r in rows if r["seed"] == "0"}
    best = min(seed0, key=lambda k: (seed0[k], list(seed0).index(k)))
    fresh = _csv(tmp_path / "o" / "fresh.csv")
    assert [(r["reinforcement.eta"], r["seed"]) for r in fresh] == [(best, "50"), (best, "51")]
    summ = _csv(tmp_path / "o" / "summary.csv")
    assert summ[-1]["seeds"] == "fresh 50-51" and summ[-1]["reinforcement.eta"] == best
    assert "Selection (pre-registered)" in (tmp_path / "o" / "README.md").read_text()


def test_select_ties_go_to_the_first_cell_and_nan_never_wins() -> None:
    class _Rule:
        metric, statistic, goal, seeds = "m", "mean", "max", None

    class _Spec:
        seed, seeds, select = 0, 2, _Rule()

    class _Plan:
        spec = _Spec()
        fields = ["x"]
        cells = [Cell(0, (1,), "reinforcement", 2, 0), Cell(1, (2,), "reinforcement", 2, 0), Cell(2, (3,), "x", 2, 0)]

    rows = [{"x": x, "seed": s, "m": v} for x, s, v in [(1, 0, 0.5), (1, 1, 0.5), (2, 0, 1.0), (2, 1, 0.0)]]
    rows += [{"x": 3, "seed": s, "m": math.nan} for s in (0, 1)]
    cell, scores = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 0 and scores == [0.5, 0.5, -math.inf]
    _Rule.goal = "min"  # the same tie, the lowest: the first again; the missing cell is +inf
    cell, scores = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 0 and scores == [0.5, 0.5, math.inf]
    _Rule.statistic = "median"  # medians 0.5 and 0.5: a tie
    cell, scores = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 0 and scores == [0.5, 0.5, math.inf]
    rows[0]["m"] = 0.4  # the first cell's median 0.45: now the lowest
    cell, scores = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 0 and scores[0] == pytest.approx(0.45)
    _Rule.goal = "max"
    cell, _ = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 1


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=30), st.integers(0, 2**31))
def test_bootstrap_against_a_naive_reference(values: list[float], seed: int) -> None:
    v = np.array(values)
    got = bootstrap(np.append(v, np.nan), 200, (seed,))  # NaN is left out
    rng = np.random.default_rng(np.random.SeedSequence([seed]))
    means, medians = [], []
    idx = rng.integers(0, v.size, size=(200, v.size))
    for row in idx:  # one resample at a time
        sample = [values[i] for i in row]
        means.append(sum(sample) / len(sample))
        medians.append(float(np.median(sample)))
    assert got["n"] == v.size
    assert got["mean"] == pytest.approx(float(np.mean(v)), abs=1e-9)
    assert got["mean_lo"] == pytest.approx(float(np.percentile(means, 2.5)), abs=1e-9)
    assert got["mean_hi"] == pytest.approx(float(np.percentile(means, 97.5)), abs=1e-9)
    assert got["median_lo"] <= got["median"] <= got["median_hi"] or v.size == 1
    assert got["median_lo"] == pytest.approx(float(np.percentile(medians, 2.5)), abs=1e-9)


def test_bootstrap_of_no_finite_value_is_nan() -> None:
    got = bootstrap(np.array([np.nan, np.inf]), 100, (0,))
    assert got["n"] == 0 and math.isnan(got["mean"]) and math.isnan(got["median_hi"])


# ----------------------------------------------------------------------------- bad files, before any work
@pytest.mark.parametrize(
    ("extra", "where", "what"),
    [
        ("bogus: 1\n", "bogus", "unknown key"),
        ("select: {metric: held_9, fresh: {seed: 100, seeds: 2}}\n", "select.metric", "unknown column 'held_9'"),
        ("select: {metric: held_1, fresh: {seed: 1, seeds: 2}}\n", "select.fresh", "overlap"),
    ],
)
def test_bad_study_files_are_refused_with_file_and_line(tmp_path: Path, extra: str, where: str, what: str) -> None:
    f = _study(tmp_path, extra=extra)
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert_user_error(r, f"{f}:", where, what)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("old", "new", "where", "what"),
    [
        ("values: [0.1, 0.3]", "values: []", "grid[0].values", "no values"),
        ("field: reinforcement.eta", "field: reinforcement.etta", "grid[0].field", "has no field 'etta'"),
        ("field: reinforcement.eta", "field: scenario.gravity", "grid[0].field", "unknown scenario variation"),
        ("field: reinforcement.eta", "field: seed", "grid[0].field", "not a parameter"),
        ("values: [0.1, 0.3]", "values: [0.1, -0.3]", "grid[0].values[1]", "cell reinforcement.eta = -0.3"),
        ("values: [0.1, 0.3]", "values: {from: 0.1, to: 1, steps: 1000}", "grid[0].values.steps", "less than or equal"),
        (
            "reinforcement.interactions: 2",
            "reinforcement.healthy_interactions: 8",
            "set.reinforcement.healthy_interactions: cell reinforcement.eta = 0.1",
            "8 healthy interactions leave none of the 8",
        ),
        ("values: [0.1, 0.3]", "values: ['0.1', 0.3]", "grid[0].values[0]", "valid number"),
        ("values: [0.1, 0.3]", "values: [true, 0.3]", "grid[0].values[0]", "valid number"),
    ],
)
def test_bad_grids_are_refused_before_any_work(tmp_path: Path, old: str, new: str, where: str, what: str) -> None:
    f = _study(tmp_path)
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new))
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert_user_error(r, f"{f}:", where, what)
    assert len(r.stderr.splitlines()) == 1, r.stderr  # a set value's problem once, not once per cell
    assert not (tmp_path / "o").exists()


def test_more_learners_than_the_bound_are_refused_before_any_work(tmp_path: Path) -> None:
    f = _study(tmp_path)
    text = f.read_text().replace("values: [0.1, 0.3]", "values: {from: 0.1, to: 1.0, steps: 50}")
    f.write_text(text.replace("seeds: 2", "seeds: 1000"))  # 50 cells x 1000 seeds
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert_user_error(r, f"{f}:", "seeds", "50 cells x 1000 seeds", "at most 40000")
    assert not (tmp_path / "o").exists()


def test_an_experiment_base_needs_an_existing_run(tmp_path: Path) -> None:
    f = _study(tmp_path)
    f.write_text(f.read_text().replace("run: reinforcement", "run: nope"))
    with pytest.raises(SpecError, match="'nope' is not a run"):
        plan_study(load_spec(f))


def test_shipped_studies_validate_and_plan() -> None:
    for f in sorted((ROOT / "studies").glob("*.yaml")):
        sp = plan_study(load_spec(f))
        assert sp.cells and sp.blocks, f


# ----------------------------------------------------------------------------- the healthy phase
def test_healthy_interactions_run_without_faults_then_the_protocol() -> None:
    from nfgrip_cli.build import training_config
    from nfgrip_cli.specs.training import with_overrides

    spec = with_overrides(None, None, {"method": "reinforcement"}, {}, {"interactions": 5, "healthy_interactions": 2})
    cfg, _, _ = training_config(spec)
    sched = cfg.source.schedule()  # type: ignore[union-attr]
    faults = cfg.source.setup.faults  # type: ignore[union-attr]
    assert faults and all(f.start_s > 0 for f in faults)
    assert sched(0).faults == () and sched(1).faults == ()
    assert sched(2).faults == faults  # the fault's interaction: from its start time
    assert all(f.start_s == 0.0 for f in sched(3).faults) and sched(3).faults
    plain = with_overrides(None, None, {"method": "reinforcement"}, {}, {"interactions": 5})
    cfg0, _, _ = training_config(plain)
    assert cfg0.source.schedule()(0).faults == faults  # type: ignore[union-attr]
    assert "healthy_interactions" not in cfg0.hyperparameters  # files without it keep their provenance


# ----------------------------------------------------------------------------- Ray
@pytest.mark.slow
def test_ray_gives_the_same_files_as_the_local_pool(tiny_run: tuple[Path, Path, str], tmp_path: Path) -> None:
    pytest.importorskip("ray")
    f, out, _ = tiny_run
    r = run("study", f, "--out", tmp_path / "o", "--executor", "ray", "--jobs", "2")
    assert r.exit_code == 0, r.output
    for n in ("study.csv", "summary.csv"):
        assert (tmp_path / "o" / n).read_bytes() == (out / n).read_bytes()


def test_validate_reads_the_base_and_checks_every_cell(tmp_path: Path) -> None:
    f = _study(tmp_path)
    r = run("validate", f)
    assert r.exit_code == 0 and "cells: 2" in r.stdout and "jobs: 2 training, 2 judging" in r.stdout, r.output
    f.write_text(f.read_text().replace("field: reinforcement.eta", "field: hybrid.nope"))
    assert_user_error(run("validate", f), f"{f}:", "grid[0].field", "has no field 'nope'")


# ----------------------------------------------------------------------------- hostile and odd files
SMALL = """\
kind: study
name: small
base: {{experiment: {root}/experiments/{exp}.yaml, run: {run}}}
set:
  reinforcement.interactions: 2
  reinforcement.interaction_s: 2.0
{body}"""


def _small(tmp: Path, body: str, exp: str = "figure-5.11", run_id: str = "reinforcement", name: str = "s.yaml") -> Path:
    p = tmp / name
    p.write_text(SMALL.format(root=ROOT, exp=exp, run=run_id, body=textwrap.dedent(body)))
    return p


def _line(path: Path, text: str) -> int:
    """The 1-based line of the first line of ``path`` holding ``text``."""
    return next(i for i, ln in enumerate(path.read_text().splitlines(), start=1) if text in ln)


SUPERVISED = """\
kind: study
name: sup
base: {{experiment: {root}/experiments/table-5.1.yaml, run: supervised-learning}}
set:
  record.trials: 2
  supervised.max_epochs: 20
grid:
  - field: {field}
    values: {values}
seeds: 2
{extra}"""


def test_a_supervised_base_without_conditions_has_nothing_to_measure(tmp_path: Path) -> None:
    f = tmp_path / "sup.yaml"
    f.write_text(SUPERVISED.format(root=ROOT, field="supervised.eta", values="[0.3, 0.5]", extra=""))
    assert_user_error(run("validate", f), f"{f}:3: base: nothing to measure", "give conditions")
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert_user_error(r, f"{f}:3: base: nothing to measure")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("body", "where", "what"),
    [  # a field no cell's method reads: every value would give the same cell
        ("grid:\n  - field: from_scratch\n    values: [true, false]\n", "grid[0].field", "read by method supervised"),
        ("grid:\n  - field: hybrid.threshold\n    values: [0.05, 0.1]\n", "grid[0].field", "no cell reads it"),
        ("grid:\n  - field: limiter.eta\n    values: [0.05, 0.1]\n", "grid[0].field", "no cell reads it"),
    ],
)
def test_a_grid_over_a_field_no_cell_reads_is_refused(tmp_path: Path, body: str, where: str, what: str) -> None:
    f = _small(tmp_path, body + "seeds: 2\nconditions: []\n")
    assert_user_error(run("validate", f), f"{f}:", where, what)


def test_a_supervised_study_does_not_read_the_interactions(tmp_path: Path) -> None:
    f = tmp_path / "sup.yaml"
    cond = "conditions:\n  - {name: standard, scenario: standard, duration_s: 2.0}\n"
    text = SUPERVISED.format(root=ROOT, field="reinforcement.eta", values="[0.1, 0.2]", extra=cond)
    f.write_text(text)
    assert_user_error(run("validate", f), f"{f}:8: grid[0].field", "'reinforcement.eta': no cell reads it")


def test_a_supervised_base_with_conditions_gives_the_jobs_numbers(tmp_path: Path) -> None:
    """study.csv of a supervised base judged on a varied condition, against its jobs run directly; the
    training does not read the scenario's variation: one training for both cells."""
    from nfgrip_cli.repro.jobs import run_judge, run_train

    f = tmp_path / "sup.yaml"
    cond = "conditions:\n  - {name: heavy, scenario: standard, duration_s: 2.0, accel_m_s2: 20.0}\n"
    f.write_text(SUPERVISED.format(root=ROOT, field="scenario.mass_kg", values="[0.1, 0.4]", extra=cond))
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert _computed(r.stderr) == 3  # one training, two judgings
    rows = _csv(tmp_path / "o" / "study.csv")
    assert list(rows[0]) == ["scenario.mass_kg", "seed", "heavy: held", "heavy: slip_mm", "heavy: accel_slip_mm"]
    sp = plan_study(load_spec(f))
    assert len(sp.train) == 1 and len(sp.judge) == 2
    train = run_train(next(iter(sp.train.values())))
    for b in sp.blocks:
        assert b.judge_key is not None
        judged = run_judge(sp.judge[b.judge_key], train)[0]
        mass = str(sp.cells[b.cell].values[0])
        for j, seed in enumerate(b.seeds):
            row = next(r for r in rows if r["scenario.mass_kg"] == mass and r["seed"] == str(seed))
            assert float(row["heavy: held"]) == judged["c0_held"][j]
            assert float(row["heavy: slip_mm"]) == pytest.approx(judged["c0_total_slip_mm"][j], rel=1e-12)
            assert float(row["heavy: accel_slip_mm"]) == pytest.approx(judged["c0_accel_slip_mm"][j], rel=1e-12)


def test_a_healthy_phase_cell_gives_the_jobs_numbers(tmp_path: Path) -> None:
    """held_k is interaction healthy + k, healthy_held the healthy interactions' mean, against the job."""
    from nfgrip_cli.repro.jobs import run_train

    f = _small(
        tmp_path,
        "grid:\n  - field: reinforcement.healthy_interactions\n    values: [0, 2]\nseeds: 2\nconditions: []\n",
    )
    f.write_text(f.read_text().replace("interactions: 2\n", "interactions: 4\n", 1))
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    rows = _csv(tmp_path / "o" / "study.csv")
    sp = plan_study(load_spec(f))
    b = next(b for b in sp.blocks if sp.cells[b.cell].healthy == 2)
    held = run_train(sp.train[b.train_key])[0]["held"] > 0.5
    for j, seed in enumerate(b.seeds):
        row = next(r for r in rows if r["reinforcement.healthy_interactions"] == "2" and r["seed"] == str(seed))
        assert float(row["healthy_held"]) == held[:2, j].mean()
        assert [row["held_1"], row["held_2"]] == [str(float(held[2, j])), str(float(held[3, j]))]
        assert row["held_3"] == row["held_4"] == ""  # the cell has 2 interactions after its healthy phase
        assert float(row["held_fraction"]) == held[2:, j].mean()
    plain = next(r for r in rows if r["reinforcement.healthy_interactions"] == "0")
    assert plain["healthy_held"] == "" and plain["held_4"] != ""


@pytest.mark.parametrize(
    ("body", "what"),
    [
        (  # the healthy cell has 1 interaction after its healthy phase: no held_2
            "grid:\n  - field: reinforcement.healthy_interactions\n    values: [0, 1]\n"
            "select: {metric: held_2, fresh: {seed: 100, seeds: 2}}\n",
            "'held_2': 1 of 2 cell(s) do not measure it",
        ),
        (
            "grid:\n  - field: reinforcement.healthy_interactions\n    values: [0, 1]\n"
            "select: {metric: healthy_held, fresh: {seed: 100, seeds: 2}}\n",
            "no healthy interactions",
        ),
        (
            "grid:\n  - field: method\n    values: [supervised, reinforcement]\n"
            "select: {metric: held_1, fresh: {seed: 100, seeds: 2}}\n"
            "conditions:\n  - {name: standard, scenario: standard, duration_s: 2.0}\n",
            "method supervised: no interactions",
        ),
    ],
)
def test_a_selection_metric_some_cell_cannot_measure_is_refused(tmp_path: Path, body: str, what: str) -> None:
    f = _small(tmp_path, body + "seeds: 2\n" + ("" if "conditions" in body else "conditions: []\n"))
    assert_user_error(run("validate", f), f"{f}:", "select.metric", what)


DROP = "grid:\n  - field: reinforcement.eta\n    values: [0.1, 0.2]\nseeds: 2\nconditions: []\n"


def test_no_cell_selected_when_every_score_is_missing(tmp_path: Path) -> None:
    """first_held when nothing holds (a 3 kg can): no cell is selected, the fresh seeds are not run, the
    README says so, fresh.csv has its header only (no earlier one left behind)."""
    f = _small(tmp_path, DROP + "select: {metric: first_held, goal: min, fresh: {seed: 100, seeds: 2}}\n")
    f.write_text(f.read_text().replace("set:\n", "set:\n  scenario.mass_kg: 3.0\n"))
    out = tmp_path / "o"
    out.mkdir()
    (out / "fresh.csv").write_text("stale\n")
    r = run("study", f, "--out", out, "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert all(row["first_held"] == "" for row in _csv(out / "study.csv"))
    assert _computed(r.stderr) == 2  # the grid's two trainings, no fresh seeds
    assert (out / "fresh.csv").read_text().splitlines() == [(out / "study.csv").read_text().splitlines()[0]]
    text = (out / "README.md").read_text()
    assert "No cell selected" in text and "Selected:" not in text
    assert "| 0.1 | – [–, –] | 0 of 2 |" in text


def test_select_counts_a_seed_without_a_value_as_the_worst() -> None:
    """first_held, goal min: a cell where one seed held at interaction 1 and the other never held is not
    better than a cell where both held at interaction 2 (it was, when the seed without a value was
    left out); with the median, a missing value is +inf too."""

    class _Rule:
        metric, statistic, goal, seeds = "first_held", "mean", "min", None

    class _Spec:
        seed, seeds, select = 0, 2, _Rule()

    class _Plan:
        spec = _Spec()
        fields = ["x"]
        cells = [Cell(0, (1,), "reinforcement", 2, 0), Cell(1, (2,), "reinforcement", 2, 0)]

    rows = [{"x": 1, "seed": 0, "first_held": 1.0}, {"x": 1, "seed": 1, "first_held": math.nan}]
    rows += [{"x": 2, "seed": 0, "first_held": 2.0}, {"x": 2, "seed": 1, "first_held": 2.0}]
    cell, scores = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 1 and scores == [math.inf, 2.0]
    _Rule.statistic = "median"
    rows.append({"x": 1, "seed": 2, "first_held": 1.0})  # not a selection seed: left out
    cell, scores = select(_Plan(), rows)  # type: ignore[arg-type]
    assert cell is not None and cell.index == 1 and scores == [math.inf, 2.0]


def test_a_median_rule_reports_the_median_on_the_fresh_seeds(tmp_path: Path) -> None:
    f = _small(
        tmp_path,
        DROP.replace("conditions: []\n", "conditions:\n  - {name: standard, scenario: standard, duration_s: 2.0}\n")
        + "select: {metric: 'standard: slip_mm', statistic: median, goal: min, fresh: {seed: 100, seeds: 2}}\n",
    )
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    fresh = _csv(tmp_path / "o" / "summary.csv")[-1]
    assert fresh["seeds"] == "fresh 100-101"
    text = (tmp_path / "o" / "README.md").read_text()
    m = float(fresh["standard: slip_mm.median"])
    assert f"**standard: slip_mm {m:.3g} [" in text and "(median [95 % interval], 2 seeds)" in text


def test_a_fault_onset_or_pulses_after_the_interaction_ends_are_refused(tmp_path: Path) -> None:
    """A variation that moves the fault (or every pulse) past the end of the interaction or of a judging
    condition would never act: refused at its grid value."""
    f = _small(tmp_path, "grid:\n  - field: scenario.fault_onset_s\n    values: [1.0, 5.0]\nseeds: 2\nconditions: []\n")
    assert_user_error(
        run("validate", f),
        f"{f}:{_line(f, 'values: [1.0, 5.0]')}: grid[0].values[1]",
        "the fault would start at 5 s, when the interaction (reinforcement.interaction_s: 2 s) has ended",
    )
    g = _small(
        tmp_path,
        "grid:\n  - field: scenario.fault_onset_s\n    values: [1.0, 1.5]\nseeds: 2\n"
        "conditions:\n  - {name: short, scenario: sensor-failure, duration_s: 1.2}\n"
        "  - {name: from the start, scenario: sensor-failure, duration_s: 1.2, fault_from_start: true}\n",
        name="g.yaml",
    )
    assert_user_error(run("validate", g), f"{g}:", "grid[0].values[1]", "when condition 'short' (1.2 s) has ended")
    h = _small(
        tmp_path,
        "grid:\n  - field: scenario.pulses_shift_s\n    values: [0.5, 1.0]\nseeds: 2\nconditions: []\n",
        name="h.yaml",
    )
    h.write_text(h.read_text().replace("interaction_s: 2.0", "interaction_s: 4.0"))  # pulses from 3 s
    assert_user_error(run("validate", h), f"{h}:", "grid[0].values[1]", "every pulse would come after the interaction")
    assert "grid[0].values[0]" not in run("validate", h).stderr  # from 3.5 s: inside the 4 s


@pytest.mark.parametrize(
    ("set_line", "grid", "where", "what"),
    [
        ("  scenario.mass_kg: -1\n", "", "set.scenario.mass_kg", "-1: mass_kg must be a number in (0, 10]"),
        ("  scenario.mass_kg: true\n", "", "set.scenario.mass_kg", "True: mass_kg must be a number"),
        ("  reinforcement.sigma0_v: '0.1'\n", "", "set.reinforcement.sigma0_v", "Input should be a valid number"),
        (
            "  reinforcement.sigma0_v: [1, 2]\n",
            "",
            "set.reinforcement.sigma0_v",
            "a number, a name, true, false or null",
        ),
        ("  method: bogus\n", "", "set.method", "unknown method 'bogus'"),
    ],
)
def test_a_bad_set_value_is_refused_once_at_its_line(
    tmp_path: Path, set_line: str, grid: str, where: str, what: str
) -> None:
    f = _small(tmp_path, grid or DROP)
    f.write_text(f.read_text().replace("set:\n", "set:\n" + set_line))
    r = run("validate", f)
    assert_user_error(r, f"{f}:5: {where}: ", what)
    assert r.stderr.count(where) == 1, r.stderr  # not once per cell


@pytest.mark.parametrize(
    ("grid", "where", "what"),
    [
        ("method\n    values: [frozen, bogus]", "grid[0].values[1]", "unknown method 'bogus'"),
        ("method\n    values: [reinforcement, hybrid]", "grid[0].values[1]", "init "),
        ("hybrid.prelabelled\n    values: [record, missing.csv]", "grid[0].values[1]", "missing.csv: no such file"),
        ("scenario.mass_kg\n    values: [true, 0.1]", "grid[0].values[0]", "True: mass_kg must be a number"),
        ("scenario.accel_m_s2\n    values: [10, 20]", "grid[0].values[0]", "has no acceleration blocks to vary"),
        ("reinforcement.eta\n    values: [[1], 0.2]", "grid[0].values[0]", "not a list"),
        ('reinforcement.eta\n    values: ["a\\nb", 0.2]', "grid[0].values[0]", "a name is one line"),
    ],
)
def test_a_bad_grid_value_is_refused_at_its_line(tmp_path: Path, grid: str, where: str, what: str) -> None:
    body = f"grid:\n  - field: {grid}\nseeds: 2\nconditions: []\n"
    hybrid = "prelabelled" in grid  # a hybrid base
    f = _small(
        tmp_path, body, exp="table-5.1" if hybrid else "figure-5.11", run_id="hybrid" if hybrid else "reinforcement"
    )
    if "reinforcement, hybrid" in grid:  # a hierarchy start: a hybrid learns from a rule base
        f.write_text(f.read_text().replace("set:\n", "set:\n  init: hierarchy-5.4-5.5\n"))
    r = run("validate", f)
    assert_user_error(r, f"{f}:{_line(f, 'values:')}: {where}: ", what)
    assert "--init" not in r.stderr


def test_a_range_over_a_field_of_integers_gives_integers(tmp_path: Path) -> None:
    f = _small(
        tmp_path,
        "grid:\n  - field: reinforcement.healthy_interactions\n    values: {from: 0, to: 2, steps: 3}\n"
        "seeds: 2\nconditions: []\n",
    )
    f.write_text(f.read_text().replace("interactions: 2\n", "interactions: 4\n", 1))
    sp = plan_study(load_spec(f))
    assert sp.values == [[0, 1, 2]] and [c.healthy for c in sp.cells] == [0, 1, 2]
    g = _small(tmp_path, DROP.replace("[0.1, 0.2]", "{from: 0.1, to: 0.2, steps: 2}"), name="g.yaml")
    assert plan_study(load_spec(g)).values == [[0.1, 0.2]]  # a field of numbers: as they are


def test_null_is_a_value_of_a_field_that_takes_it(tmp_path: Path) -> None:
    """decay off (null) against on: the CSV says null."""
    f = _small(
        tmp_path,
        DROP.replace(
            "reinforcement.eta\n    values: [0.1, 0.2]", "reinforcement.decay_interactions\n    values: [null, 5]"
        ),
    )
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert [r["reinforcement.decay_interactions"] for r in _csv(tmp_path / "o" / "study.csv")] == [
        "null",
        "null",
        "5",
        "5",
    ]
    assert "`reinforcement.decay_interactions` ∈ {null, 5}" in (tmp_path / "o" / "README.md").read_text()
    g = _small(tmp_path, DROP.replace("[0.1, 0.2]", "[null, 0.2]"), name="g.yaml")
    assert_user_error(
        run("validate", g), f"{g}:", "grid[0].values[0]", "reinforcement.eta: Input should be a valid number"
    )


@pytest.mark.parametrize("two", [False, True])
def test_a_condition_name_with_markup_stays_in_its_table_cell_and_figure(tmp_path: Path, two: bool) -> None:
    """A ``|`` stays in its Markdown cell; a ``$`` is text in the figure (it would start matplotlib's
    mathtext, and its parser fail after the work)."""
    name = "a | b: <i>c</i>, $\\frac{$ d"
    grid = DROP.replace("[0.1, 0.2]", "[0.1]")
    if two:
        grid = grid.replace("seeds:", "  - field: reinforcement.sigma0_v\n    values: [0.5]\nseeds:")
    f = _small(
        tmp_path,
        grid.replace("conditions: []\n", f"conditions:\n  - {{name: '{name}', scenario: standard, duration_s: 2.0}}\n")
        + f"metric: '{name}: slip_mm'\n",
    )
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert f"{name}: slip_mm" in _csv(tmp_path / "o" / "study.csv")[0]
    assert (tmp_path / "o" / "figure.png").read_bytes()[:4] == b"\x89PNG"
    header = next(ln for ln in (tmp_path / "o" / "README.md").read_text().splitlines() if ln.startswith("| reinf"))
    assert "| a \\| b: <i>c</i>, $\\frac{$ d: slip_mm: mean [95 % interval] | seeds |" in header


def test_the_bootstrap_and_the_learner_interactions_are_bounded_before_any_work(tmp_path: Path) -> None:
    f = _small(tmp_path, DROP.replace("seeds: 2", "seeds: 1000").replace("0.2]", "0.2, 0.3]") + "bootstrap: 100000\n")
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert_user_error(
        r, f"{f}:{_line(f, 'bootstrap:')}: bootstrap: 100,000 resamples x 3,000 learners", "at most 1,000,000,000"
    )
    assert not (tmp_path / "o").exists()
    g = _small(
        tmp_path,
        DROP.replace("[0.1, 0.2]", "[0.1]").replace("seeds: 2", "seeds: 1000")
        + "select: {metric: held_1, fresh: {seed: 5000, seeds: 1000}}\nbootstrap: 100\n",
        name="g.yaml",
    )
    g.write_text(g.read_text().replace("interactions: 2\n", "interactions: 1500\n", 1))
    assert_user_error(run("validate", g), f"{g}:", "seeds: 3,000,000 learner-interactions", "and the fresh seeds")


def test_a_limiter_cell_on_a_base_judged_with_a_limiter_is_refused(tmp_path: Path) -> None:
    f = _small(
        tmp_path,
        "grid:\n  - field: method\n    values: [limiter]\nseeds: 2\n",
        exp="figure-5.23",
        run_id="limiter-printed",
    )
    f.write_text(f.read_text().replace("set:\n", "set:\n  init: limiter-5.6\n"))
    assert_user_error(run("validate", f), f"{f}:", "grid[0].values[0]", "judged with the limiter it learns")


def test_a_damaged_cache_entry_is_recomputed_and_said(tiny_run: tuple[Path, Path, str], tmp_path: Path) -> None:
    import shutil

    f, out, _ = tiny_run
    mine = tmp_path / "out"
    shutil.copytree(out, mine)
    victim = sorted((mine / "cache").glob("*.npz"))[0]
    victim.write_bytes(b"not an npz")
    r = run("study", f, "--out", mine, "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert "recomputed: damaged cache entry" in r.stderr and "(1 damaged cache entry recomputed)" in r.stderr
    assert (mine / "study.csv").read_bytes() == (out / "study.csv").read_bytes()


def test_summary_csv_is_the_bootstrap_of_study_csv(tiny_run: tuple[Path, Path, str]) -> None:
    """Every number of summary.csv recomputed from study.csv with a naive bootstrap (one resample at a
    time, from the study's documented seeds: the study's seed, the cell's index, the column's index)."""
    f, out, _ = tiny_run
    sp = plan_study(load_spec(f))
    rows, summ = _csv(out / "study.csv"), _csv(out / "summary.csv")
    cols = sp.columns()
    assert [k for k in summ[0]] == ["reinforcement.eta", "seeds", "n"] + [
        f"{c}.{s}" for c in cols for s in ("mean", "mean_lo", "mean_hi", "median", "median_lo", "median_hi", "n")
    ]
    for cell, s in zip(sp.cells, summ, strict=True):
        mine = [r for r in rows if r["reinforcement.eta"] == s["reinforcement.eta"]]
        for m, col in enumerate(cols):
            vals = [float(r[col]) for r in mine if r[col] != ""]
            assert s[f"{col}.n"] == str(len(vals))
            rng = np.random.default_rng(np.random.SeedSequence([0, cell.index, m, 0]))
            idx = rng.integers(0, len(vals), size=(2000, len(vals)))
            means = [sum(vals[i] for i in row) / len(row) for row in idx]
            medians = [float(np.median([vals[i] for i in row])) for row in idx]
            want = {
                "mean": sum(vals) / len(vals),
                "mean_lo": np.percentile(means, 2.5),
                "mean_hi": np.percentile(means, 97.5),
                "median": float(np.median(vals)),
                "median_lo": np.percentile(medians, 2.5),
                "median_hi": np.percentile(medians, 97.5),
            }
            for k, v in want.items():
                assert float(s[f"{col}.{k}"]) == pytest.approx(v, abs=1e-12), (col, k)


def test_the_bootstrap_in_blocks_draws_what_one_array_draws(monkeypatch: pytest.MonkeyPatch) -> None:
    import nfgrip_cli.repro.study_results as study

    v = np.random.default_rng(3).normal(size=37)
    whole = study.bootstrap(v, 1000, (7,))
    monkeypatch.setattr(study, "_CHUNK", 100)  # 2 resamples a block
    assert study.bootstrap(v, 1000, (7,)) == whole


def test_an_unknown_study_name_is_refused_in_english(tmp_path: Path) -> None:
    r = run("study", "no-such-study", "--out", tmp_path / "o")
    assert_user_error(r, "no-such-study: no such file, and no shipped study of that name", "eta-sigma")


@pytest.mark.slow
def test_ray_with_a_selection_gives_the_same_files_as_the_local_pool(tmp_path: Path) -> None:
    """One Ray instance for the grid and the selected cell's fresh seeds."""
    pytest.importorskip("ray")
    f = _small(tmp_path, DROP + "select: {metric: held_2, fresh: {seed: 100, seeds: 2}}\n")
    local = run("study", f, "--out", tmp_path / "local", "--jobs", "1")
    assert local.exit_code == 0, local.output
    r = run("study", f, "--out", tmp_path / "ray", "--executor", "ray", "--jobs", "2")
    assert r.exit_code == 0, r.output
    for n in ("study.csv", "summary.csv", "fresh.csv"):
        assert (tmp_path / "ray" / n).read_bytes() == (tmp_path / "local" / n).read_bytes(), n
    assert _csv(tmp_path / "ray" / "fresh.csv")  # the selected cell ran on the fresh seeds


def test_the_results_layer_imports_no_front_end_library() -> None:
    """repro/ (the study's cells, rows, summary and selection among them) imports neither rich nor typer
    (nor matplotlib or ray): the command line and the rendering do."""
    import subprocess
    import sys

    code = (
        "import importlib, pkgutil, sys, nfgrip_cli.repro as r\n"
        "for m in pkgutil.iter_modules(r.__path__): importlib.import_module('nfgrip_cli.repro.' + m.name)\n"
        "print(sorted(m for m in ('rich', 'typer', 'matplotlib', 'ray') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_a_rerun_with_another_description_name_or_bootstrap_computes_nothing(
    tiny_run: tuple[Path, Path, str], tmp_path: Path
) -> None:
    """What does not enter a job (the prose, the study's name, the summary's resamples) keeps the cache."""
    import shutil

    f, out, _ = tiny_run
    mine = tmp_path / "out"
    shutil.copytree(out, mine)
    g = tmp_path / "renamed.yaml"
    text = f.read_text().replace("name: tiny\n", "name: renamed\ndescription: another text\nbootstrap: 500\n")
    g.write_text(text)
    r = run("study", g, "--out", mine, "--jobs", "1", "--quiet")
    assert r.exit_code == 0, r.output
    assert _computed(r.stderr) == 0
    assert (mine / "study.csv").read_bytes() == (out / "study.csv").read_bytes()


def test_a_study_without_matplotlib_writes_everything_but_the_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The figure comes after the work: without the plot extra the numbers are still written (they were
    lost with an error at the end), and the README says why there is no figure."""
    import nfgrip_cli.report.plots as plots
    from nfgrip_cli.errors import InputError

    def no_matplotlib() -> None:
        raise InputError("plotting needs matplotlib: pip install 'nfgrip[plot]' (or pip install matplotlib)")

    monkeypatch.setattr(plots, "_pyplot", no_matplotlib)
    f = _small(tmp_path, DROP)
    r = run("study", f, "--out", tmp_path / "o", "--jobs", "1")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["README.md", "cache", "study.csv", "summary.csv"]
    assert "(No figure: matplotlib is not installed" in (tmp_path / "o" / "README.md").read_text()


def test_a_limiter_run_on_a_learned_controller_points_to_its_training_file(tmp_path: Path) -> None:
    f = _small(
        tmp_path,
        "grid:\n  - field: limiter.eta\n    values: [0.05, 0.1]\nseeds: 2\n",
        exp="table-5.6",
        run_id="limiter",
    )
    r = run("validate", f)
    assert_user_error(
        r, f"{f}:3: base.run: run 'limiter' takes controller (1) from run 'hierarchy'", "limiter-standard.yaml}"
    )
    training = r.stderr.split("base: {training: ")[1].split("}")[0]
    f.write_text(
        f.read_text().replace(f"experiment: {ROOT}/experiments/table-5.6.yaml, run: limiter", f"training: {training}")
    )
    r = run("validate", f)
    assert r.exit_code == 0 and "study ok" in r.stdout, r.output
