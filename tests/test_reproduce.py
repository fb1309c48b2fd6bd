"""`nfgrip reproduce`: the report's structure, its numbers against the same runs made directly, the cache,
bad input; the claim rules and the table comparison against naive references."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from nfgrip_cli.cli import app
from nfgrip_cli.repro import claims as cl

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]
VERDICTS = {"reproduced", "partly", "not reproduced"}


def _reproduce(out: Path, *names: str, seeds: int = 2) -> tuple[dict, str]:  # type: ignore[type-arg]
    r = runner.invoke(app, ["reproduce", *names, "--quick", "--seeds", str(seeds), "--jobs", "1", "--out", str(out)])
    assert r.exit_code == 0, r.output
    return json.loads((out / "report.json").read_text()), r.output


def _provenance(out: Path) -> dict[str, bool]:
    """job label -> came from the cache, read from the README's provenance table."""
    rows = {}
    text = (out / "README.md").read_text()
    for line in text[text.index("## Provenance") :].splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 4 and cells[2] in ("yes", "no"):
            rows[cells[0]] = cells[2] == "yes"
    return rows


@pytest.mark.slow
def test_quick_report_structure_and_its_numbers_equal_the_same_runs_made_directly(tmp_path: Path) -> None:
    report, _ = _reproduce(tmp_path / "r", "figure-5.10")
    assert set(report["claims"]) == {"1"}
    c = report["claims"]["1"]
    assert c["verdict"] in VERDICTS and c["rule"] == cl.VERDICT_RULE
    assert c["experiments"] == ["figure-5.10"] and c["seeds"] == [100, 101]
    assert c["conditions"] and all({"text", "value", "holds", "core"} <= set(x) for x in c["conditions"])
    assert (tmp_path / "r" / "README.md").read_text().startswith("# nfgrip reproduce")
    run = report["experiments"]["figure-5.10"]["runs"]["supervised"]
    # the same trial through `nfgrip compare` (its supervised method is the frozen Table 5.1 (i))
    args = [
        "compare",
        "-m",
        "supervised",
        "--seeds",
        "2",
        "--interactions",
        "8",
        "--json",
        "--config",
        str(ROOT / "training" / "reinforcement-eligibility.yaml"),
    ]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    direct = json.loads(r.stdout)["per_method"]["supervised"]
    assert run["held_per_interaction"] == direct["held"]
    assert run["judged"]["section-5.5 (no fault)"]["held"] == direct["greedy_held"]["section-5.5"]
    assert run["judged"]["standard (no fault)"]["held"] == direct["greedy_held"]["standard"]
    assert run["judged"]["fault gain 4"]["held"] == direct["held_out"]["fault gain 4"]
    assert run["judged"]["210 g can"]["held"] == direct["held_out"]["210 g can"]
    # and one judged number against a direct `nfgrip simulate`
    r = runner.invoke(app, ["simulate", "-r", "table-5.1-supervised", "-s", "standard", "--json"])
    assert r.exit_code == 0, r.output
    sim = json.loads(r.stdout)[0]
    assert run["judged"]["standard (no fault)"]["total_slip_mm"][0] == sim["slip_total_mm"]
    assert run["judged"]["standard (no fault)"]["accel_slip_mm"][0] == sim["slip_phase_mm"]["acceleration"]
    # the claim's numbers are the run's numbers
    assert c["numbers"]["figure-5.10"]["held_per_interaction"] == run["held_per_interaction"]


@pytest.mark.slow
def test_a_rerun_computes_nothing_and_changing_one_file_reruns_exactly_its_jobs(tmp_path: Path) -> None:
    exp = tmp_path / "exp"
    exp.mkdir()
    shutil.copy(ROOT / "rulebases" / "table-5.1-supervised.yaml", exp / "mine.yaml")
    for name in ("figure-5.10", "table-5.2"):
        text = (ROOT / "experiments" / f"{name}.yaml").read_text().replace("../training/", str(ROOT / "training") + "/")
        (exp / f"{name}.yaml").write_text(text.replace("init: table-5.1-supervised", "init: mine.yaml"))
    files = [str(exp / "figure-5.10.yaml"), str(exp / "table-5.2.yaml")]
    out = tmp_path / "r"
    first, _ = _reproduce(out, *files, seeds=1)
    assert not any(_provenance(out).values())
    again, log = _reproduce(out, *files, seeds=1)
    assert all(_provenance(out).values()) and "0 computed" in log
    assert (out / "report.json").read_text() == json.dumps(again, indent=1, sort_keys=True) + "\n"
    assert again == first
    # one confidence of the start rule base changes: figure-5.10's jobs rerun, table-5.2's do not
    rb = (exp / "mine.yaml").read_text()
    (exp / "mine.yaml").write_text(rb.replace("0.9", "0.85", 1))
    _reproduce(out, *files, seeds=1)
    prov = _provenance(out)
    assert prov and all(cached == (not label.startswith("figure-5.10")) for label, cached in prov.items()), prov


def test_bad_input_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "r"
    r = runner.invoke(app, ["reproduce", "figure-9.99", "--quick", "--out", str(out)])
    assert r.exit_code == 2 and "figure-9.99" in r.output and not out.exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "experiments" / "figure-5.16.yaml").read_text().replace("id: feedback", "id: other"))
    r = runner.invoke(app, ["reproduce", str(bad), "--quick", "--out", str(out)])
    assert r.exit_code == 2 and "bad.yaml" in r.output and "claim 4" in r.output and not out.exists()
    assert "Traceback" not in r.output
    afile = tmp_path / "file"
    afile.write_text("x")
    r = runner.invoke(app, ["reproduce", "figure-5.10", "--quick", "--out", str(afile)])
    assert r.exit_code == 2 and "not a folder" in r.output and afile.read_text() == "x"


@pytest.mark.slow
def test_the_shipped_experiments_validate() -> None:
    files = sorted(str(p) for p in (ROOT / "experiments").glob("*.yaml"))
    assert len(files) == 12
    r = runner.invoke(app, ["validate", *files])
    assert r.exit_code == 0, r.output


# ----------------------------------------------------------------------------- the rules
def _c(holds: bool, core: bool = True) -> cl.Condition:
    return cl.Condition("x", 0, holds, core)


def test_verdict_rule() -> None:
    assert cl.verdict([_c(True), _c(True, False)]) == "reproduced"
    assert cl.verdict([_c(True), _c(False, False)]) == "partly"
    assert cl.verdict([_c(False), _c(True, False)]) == "not reproduced"
    assert cl.verdict([_c(False), _c(True)]) == "partly"


def _judged(held: list[float], slip: list[float], faulty: bool = False) -> cl.Judged:
    h, s = np.array(held, float), np.array(slip, float)
    return cl.Judged(h, s, s, np.zeros_like(s), np.zeros_like(s), faulty)


def test_claim_4_reads_the_paired_slip() -> None:
    nofb = cl.RunOutcome("i", judged={"std": _judged([1, 1, 1], [10, 12, 11]), "x": _judged([1, 0, 1], [5, 30, 5])})
    fb = cl.RunOutcome("ii", judged={"std": _judged([1, 1, 1], [2, 3, 20]), "x": _judged([1, 1, 1], [1, 1, 1])})
    res = cl.claim_4(nofb, fb)
    assert [c["holds"] for c in res["conditions"]] == [True, False, True]  # 2 of 3 paired seeds: < 80 %
    assert res["verdict"] == "partly"
    fb2 = cl.RunOutcome("ii", judged={"std": _judged([1, 1, 1], [2, 3, 4]), "x": _judged([1, 1, 1], [1, 1, 1])})
    assert cl.claim_4(nofb, fb2)["verdict"] == "reproduced"


def test_claim_1_needs_the_healthy_grip_and_the_drop() -> None:
    held = np.array([[1, 1], [0, 0], [0, 0]], float)
    sup = cl.RunOutcome("s", held=held, judged={"ok": _judged([1, 1], [0, 0]), "f": _judged([0, 0], [30, 30], True)})
    assert cl.claim_1(sup)["verdict"] == "reproduced"
    weak = cl.RunOutcome("s", held=held, judged={"ok": _judged([1, 0], [0, 0])})
    assert cl.claim_1(weak)["verdict"] == "partly"


def _naive_cell(w: np.ndarray, z: np.ndarray, a: np.ndarray) -> list[float]:
    out = []
    for row in w:
        n = sum(row[k] * a[k] * z[k] for k in range(len(z)))
        d = sum(row[k] * a[k] for k in range(len(z)))
        out.append(n / d if d > 0 else float("nan"))
    return out


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 6), st.integers(1, 5), st.integers(0, 2**31 - 1))
def test_cell_outputs_against_a_naive_loop(p: int, k: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    w = rng.random((p, k)) * (rng.random((p, k)) > 0.3)
    z, a = rng.normal(size=k), rng.random(k) + 0.1
    got = cl.cell_outputs(w, z, a)
    want = np.array(_naive_cell(w, z, a))
    assert np.allclose(got, want, equal_nan=True)


def test_spearman_against_hand_values() -> None:
    assert cl.spearman(np.array([1.0, 2, 3, 4]), np.array([10.0, 20, 30, 40])) == pytest.approx(1.0)
    assert cl.spearman(np.array([1.0, 2, 3, 4]), np.array([4.0, 3, 2, 1])) == pytest.approx(-1.0)
    # ties take their average rank: ranks (0, 1.5, 1.5, 3) against (0, 1, 2, 3)
    ra, rb = np.array([0, 1.5, 1.5, 3]), np.arange(4.0)
    want = np.mean((ra - ra.mean()) * (rb - rb.mean())) / (ra.std() * rb.std())
    assert cl.spearman(np.array([1.0, 2, 2, 5]), np.array([1.0, 2, 3, 4])) == pytest.approx(want)
    assert np.isnan(cl.spearman(np.ones(3), np.arange(3.0)))


@pytest.mark.slow
def test_the_limiter_learns_on_each_learners_own_hierarchy(tmp_path: Path) -> None:
    """Figure 5.21 as the chapter trains it: controller (1) first, then controller (2) on it, frozen."""
    from nfgrip_cli.repro.plan import build_plan, execute
    from nfgrip_cli.specs import load_spec

    plan = build_plan([load_spec(ROOT / "experiments" / "table-5.6.yaml")], quick=True, seeds=2)
    out = execute(plan, tmp_path / "cache", 1)
    runs = plan.experiments[0].runs
    hier, lim = out.payloads[runs["hierarchy"].train_key][0], out.payloads[runs["limiter"].train_key][0]
    for b in (0, 1):  # the limiter's controller (1) is the hierarchy its learner learned
        assert np.array_equal(lim["c1_w0"][b], hier["w0"][b]) and np.array_equal(lim["c1_w1"][b], hier["w1"][b])
    assert lim["w0"].shape == (2, 32, 4)  # Table 5.6: force (4 sets) x voltage (8 sets) cells, |a_max| Z..L
    assert not np.array_equal(lim["w0"][0], lim["w0"][1])  # each learner its own
    assert lim["held"].shape == (runs["limiter"].interactions, 2)


def test_a_condition_varies_friction_keeping_the_kinetic_to_static_ratio() -> None:
    from nfgrip_cli.repro.plan import condition_setup
    from nfgrip_cli.specs.experiment import ConditionSpec

    exp = ROOT / "experiments" / "figure-5.16.yaml"
    base, _ = condition_setup(exp, 0, ConditionSpec(name="standard", scenario="standard"))
    low, _ = condition_setup(exp, 1, ConditionSpec(name="low", scenario="standard", mu_static=0.88))
    assert low.obj.mu_static == 0.88 and base.obj.mu_static != 0.88
    assert low.obj.mu_kinetic / low.obj.mu_static == pytest.approx(base.obj.mu_kinetic / base.obj.mu_static)
    assert low.obj.mass_kg == base.obj.mass_kg


@pytest.mark.slow
def test_reproduce_on_ray_gives_the_same_report_as_the_local_pool(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    base = ["reproduce", "table-5.2", "--quick", "--seeds", "2", "--jobs", "2"]
    local = runner.invoke(app, [*base, "--out", str(tmp_path / "local")])
    assert local.exit_code == 0, local.output
    ray = runner.invoke(app, [*base, "--executor", "ray", "--out", str(tmp_path / "ray")])
    assert ray.exit_code == 0, ray.output
    assert (tmp_path / "ray" / "report.json").read_bytes() == (tmp_path / "local" / "report.json").read_bytes()
    bad = runner.invoke(app, [*base, "--executor", "dask", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "--executor 'dask'" in bad.output and not (tmp_path / "x").exists()


def _run(method: str, path_error: float = 0.0, diverged: float | None = 0.0) -> dict:  # type: ignore[type-arg]
    judged = {"held": 1.0, "accel_slip_mm": [0.0] * 4, "total_slip_mm": [2.5] * 4, "path_error_m_s": [path_error] * 4}
    return {
        "label": "a run",
        "method": method,
        "start": "table-5.1-supervised",
        "interactions": 8,
        "minutes": None,
        "possible_rules": 160,
        "held_per_interaction": [1.0, 0.75],
        "diverged_fraction": diverged,
        "judged": {"standard": judged},
        "printed": {"standard": {"held": 1.0, "accel_slip_mm": 0.0}},
    }


def test_run_tables_show_only_the_columns_that_apply_and_counts_as_x_of_n() -> None:
    from nfgrip_cli.report.reproduce import run_markdown

    frozen = "\n".join(run_markdown(_run("frozen"), 4))
    assert "critics diverged" not in frozen and "path error" not in frozen
    assert "| standard | 4 of 4 |" in frozen and "4 3" in frozen
    rl = "\n".join(run_markdown(_run("reinforcement", diverged=0.75), 4))
    assert "critics diverged: 3 of 4" in rl and "0.75" not in rl
    limiter = "\n".join(run_markdown(_run("limiter", path_error=7.5), 4))
    assert "path error (m/s)" in limiter and "7.5" in limiter
    scratch = run_markdown(_run("supervised") | {"label": "(i) supervised, from scratch"}, 4, from_scratch=True)[0]
    assert "from table-5.1-supervised" not in scratch and "from scratch (uniform confidences" in scratch


def test_a_quote_whose_numbers_differ_from_the_printed_tables_gets_a_remark() -> None:
    from types import SimpleNamespace

    from nfgrip_cli.report.reproduce import quote_remark

    def table(title: str, printed: float) -> object:
        named = [{"cell": "slip L, force Z", "then": "VVL", "printed": printed}]
        return SimpleNamespace(comparison=SimpleNamespace(title=title, named=named))

    tables = [table("Table 5.1 (i)", 0.9), table("Table 5.1 (ii)", 0.7), table("Table 5.1 (iii)", 1.0)]
    quote = "a high confidence for all three (0.9, 0.8 and 0.8 for (i), (ii) and (iii) respectively)"
    remark = " ".join(quote_remark(quote, tables))  # type: ignore[arg-type]
    assert "quotes 0.9, 0.8, 0.8" in remark and "print 0.9, 0.7, 1.0" in remark and "0.7 in Table 5.1 (ii)" in remark
    assert quote_remark("(0.9, 0.7 and 1.0)", tables) == []  # type: ignore[arg-type]


@pytest.mark.slow
def test_the_report_opens_with_what_departs_from_the_chapter_with_links_that_resolve(tmp_path: Path) -> None:
    out = tmp_path / "r"
    _, output = _reproduce(out, "figure-5.11")
    text = (out / "README.md").read_text()
    assert text.index("## What departs from the chapter") < text.index("## Summary")
    section = text[text.index("## What departs") : text.index("## Summary")]
    for title in ("Sign-consistent constants", "The simulated operator", "The calibrated plant", "Protocol choices"):
        assert f"**{title}.**" in section or title == "The simulated operator", title
    import re

    assert re.search(r"the chapter's constants\): critics diverged in [12] of 2 seeds", section)

    for target in re.findall(r"\]\(([^)#]+)\)", section):
        assert (out / target).resolve().exists(), target
    assert "#what-changed-from-the-chapters-constants" in section and "### What changed" in text
    assert "What departs from the chapter" in output and "Sign-consistent constants" in output
    assert (out / "learning-5.11.png").read_bytes().startswith(b"\x89PNG")
    assert "](learning-5.11.png)" in text
