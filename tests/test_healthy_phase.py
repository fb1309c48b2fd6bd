"""An experiment run's healthy phases (``healthy_interactions``): one training per phase N, each counted from
its interaction with the fault, reported and read by claims 2 and 3 (the chapter's phase as their core)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_cli import assert_user_error, run

from nfgrip_cli.experiments.compare import TraceRecorder
from nfgrip_cli.repro import claims as cl
from nfgrip_cli.repro.plan import build_plan
from nfgrip_cli.specs import load_spec

ROOT = Path(__file__).resolve().parents[1]


def _files(tmp: Path, **run_fields: object) -> Path:
    """A 2 s-interaction training file and an experiment of one reinforcement run (claim 2) with ``run_fields``."""
    train = yaml.safe_load((ROOT / "training" / "reinforcement-eligibility.yaml").read_text())
    train["reinforcement"]["interaction_s"] = 2.0
    (tmp / "train.yaml").write_text(yaml.safe_dump(train))
    run_spec = {
        "id": "reinforcement",
        "label": "GARIC",
        "method": "reinforcement",
        "training": "train.yaml",
        "interactions": 6,
        **run_fields,
    }
    exp = {
        "kind": "experiment",
        "name": "healthy-test",
        "title": "t",
        "reproduces": "Figure 5.11",
        "claims": ["2"],
        "quote": "q",
        "seeds": 1,
        "runs": [run_spec],
    }
    path = tmp / "exp.yaml"
    path.write_text(yaml.safe_dump(exp, sort_keys=False))
    return path


def test_one_training_per_healthy_phase_counted_from_the_fault(tmp_path: Path) -> None:
    plain = build_plan([load_spec(_files(tmp_path), expect="experiment")], quick=False)
    plan = build_plan([load_spec(_files(tmp_path, healthy_interactions=[3, 0]), expect="experiment")], quick=False)
    rp = plan.experiments[0].runs["reinforcement"]
    assert set(rp.variants) == {3, 0} and rp.train_key == rp.variants[3] and rp.healthy == 3
    assert rp.interactions == 6  # counted from the interaction with the fault
    job = plan.train[rp.variants[3]]
    assert job.interactions == 9 and job.config.source.healthy == 3
    sched = job.config.source.schedule()
    assert not any(sched(i).faults for i in range(3)) and sched(3).faults
    # the phase N = 0 is the run without a healthy phase: the same job
    assert rp.variants[0] == plain.experiments[0].runs["reinforcement"].train_key
    assert plan.train[rp.variants[0]].interactions == 6


def test_a_healthy_phase_training_is_served_from_the_cache(tmp_path: Path) -> None:
    """Its entry holds the traces from the fault's interaction on (not the healthy phase's): the cache's
    check expects those, so a rerun reads it back instead of training again."""
    from nfgrip_cli.repro.cache import load_cached, store
    from nfgrip_cli.repro.jobs import run_train

    plan = build_plan([load_spec(_files(tmp_path, healthy_interactions=[3]), expect="experiment")], quick=False)
    job = plan.train[plan.experiments[0].runs["reinforcement"].train_key]
    payload = run_train(job)
    assert payload[1]["traces"] == 6 and "trace5_t_s" in payload[0] and "trace6_t_s" not in payload[0]
    store(tmp_path / "cache", job.key, payload)
    got = load_cached(tmp_path / "cache", job.key, job)
    assert got is not None and np.array_equal(got[0]["held"], payload[0]["held"])


@pytest.mark.slow  # a reproduce run (with its calibration): a minute on a loaded machine
def test_every_phase_in_the_report_and_the_claim(tmp_path: Path) -> None:
    out = tmp_path / "r"
    args = ["--quick", "--seeds", "1", "--jobs", "1", "--quiet", "--out", out]
    r = run("reproduce", _files(tmp_path, healthy_interactions=[2, 0]), *args)
    assert r.exit_code == 0, r.output
    report = json.loads((out / "report.json").read_text())
    runs = report["experiments"]["healthy-test"]["runs"]["reinforcement"]
    assert runs["healthy_interactions"] == 2 and runs["held_healthy_phase"] == 1.0
    by = runs["held_per_interaction_by_healthy"]
    assert set(by) == {"0", "2"} and all(len(v) == 6 for v in by.values())
    assert runs["held_per_interaction"] == by["2"]  # the run's own phase (the first listed), from the fault on
    claim = report["claims"]["2"]
    assert "the (absolute) first interaction" in claim["reading"]
    numbers = claim["numbers"]["healthy-test"]
    assert numbers["chapter_healthy_interactions"] == 0
    assert numbers["held_per_interaction"] == by["0"]
    assert {k: v["held_per_interaction"] for k, v in numbers["by_healthy_interactions"].items()} == by
    texts = [(c["core"], c["text"]) for c in claim["conditions"]]
    assert [core for core, t in texts if "after 2 healthy interactions" in t] == [False, False]
    assert "the core conditions are read at N = 0" in (out / "README.md").read_text()


def _outcome(held_by: dict[int, list[list[float]]]) -> cl.RunOutcome:
    phases = {n: np.array(h, dtype=float) for n, h in held_by.items()}
    first = next(iter(phases))
    return cl.RunOutcome("x", held=phases[first], healthy=first, after_fault=phases)


def test_claim_2_core_at_no_healthy_phase_the_others_region() -> None:
    recovers = [[1, 1], [0, 0], [0, 0], [0, 0], [1, 1], [1, 1]]
    stuck = [[1, 1], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0]]
    res = cl.claim_2(_outcome({0: recovers, 30: stuck}))
    # N = 0: the two sentences (core), the greedy controller (region: no conditions judged here); N = 30: region
    assert [(c["core"], c["holds"]) for c in res["conditions"]] == [(True, True), (True, True), (False, False)] + [
        (False, True),
        (False, False),
    ]
    assert res["verdict"] == "partly" and res["numbers"]["chapter_healthy_interactions"] == 0
    assert res["numbers"]["by_healthy_interactions"]["30"]["held_interaction_6_fraction"] == 0.0
    odd = [[1, 1], [1, 1], [1, 1], [1, 1], [1, 1], [0, 0]]  # no failure first, a drop at the 5th after
    assert cl.claim_2(_outcome({0: odd, 30: recovers}))["verdict"] == "not reproduced"  # the core: N = 0


def test_claim_3_core_at_the_shortest_healthy_phase() -> None:
    def three(h: list[list[float]]) -> dict[int, list[list[float]]]:
        return {0: [[1, 1], [0, 0]], 10: h, 30: [[1, 1], [0, 0]]}

    holds, drops = [[1, 1], [1, 1]], [[1, 1], [0, 0]]
    sup, rl = _outcome(three(drops)), _outcome(three(drops))
    res = cl.claim_3(sup, rl, _outcome(three(holds)))
    assert res["numbers"]["chapter_healthy_interactions"] == 10 and "trained system" in res["reading"]
    core = [c for c in res["conditions"] if c["core"]]
    assert len(core) == 3 and all(c["holds"] and "after 10 healthy" in c["text"] for c in core)
    assert res["verdict"] == "partly"  # N = 0 and 30: the hybrid drops like the others
    # without phases the one trial is read (as before phases existed)
    plain = cl.claim_3(
        cl.RunOutcome("s", held=np.array(drops, float)),
        cl.RunOutcome("r", held=np.array(drops, float)),
        cl.RunOutcome("h", held=np.array(holds, float)),
    )
    assert plain["verdict"] == "reproduced" and plain["numbers"]["chapter_healthy_interactions"] == 0


def test_traces_start_at_the_interaction_with_the_fault() -> None:
    rec = TraceRecorder(0.1, keep=2, skip=3)
    for i in range(6):
        rec.record(np.zeros((1, 2)), np.array([float(i)]), {"slip": np.zeros(1), "force": np.zeros(1)}, np.zeros(1))
        rec.close()
    assert [t["voltage_v"].ravel().tolist() for t in rec.interactions] == [[3.0], [4.0]]


@pytest.mark.parametrize(
    ("fields", "where", "what"),
    [
        ({"healthy_interactions": [0, 10, 0]}, "runs[0].healthy_interactions[2]", "0 is listed twice"),
        ({"healthy_interactions": [-1]}, "runs[0].healthy_interactions[0]", "greater than or equal to 0"),
        ({"healthy_interactions": []}, "runs[0].healthy_interactions", "at least 1"),
        ({"healthy_interactions": [10], "interactions": None, "minutes": 1.0}, "runs[0].minutes", "not minutes"),
        (
            {"healthy_interactions": [10], "method": "supervised", "training": None, "interactions": None},
            "runs[0].healthy_interactions",
            "operator's demonstrations",
        ),
    ],
)
def test_bad_healthy_phases_exit_2(tmp_path: Path, fields: dict[str, object], where: str, what: str) -> None:
    path = _files(tmp_path, **fields)
    data = yaml.safe_load(path.read_text())
    data["runs"][0] = {k: v for k, v in data["runs"][0].items() if v is not None}
    if fields.get("method") == "supervised":
        data["claims"] = []
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    assert_user_error(run("validate", path), str(path), where, what)


def test_a_study_of_a_run_trains_its_own_healthy_phase(tmp_path: Path) -> None:
    from nfgrip_cli.repro.study import plan_study

    _files(tmp_path, healthy_interactions=[3, 0])
    study = tmp_path / "study.yaml"
    study.write_text(
        "kind: study\nname: s\nbase: {experiment: exp.yaml, run: reinforcement}\n"
        "grid:\n  - field: reinforcement.eta\n    values: [0.1]\nseeds: 1\nconditions: []\n"
    )
    sp = plan_study(load_spec(study, expect="study"))
    assert [(c.healthy, c.interactions) for c in sp.cells] == [(3, 9)]  # the run's first phase, then its 6
