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
from nfgrip_cli.repro.study import Cell, bootstrap, plan_study, select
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
    assert cell.index == 0 and scores[:2] == [0.5, 0.5] and math.isnan(scores[2])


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
            "grid",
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
    assert_user_error(r, f"{f}", where, what)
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
