"""The hybrid as Section 5.4.3 describes it (the background network over the whole rule grid, each learner's own
demonstrations), its declared ablations, the start from uniform confidences (claim 7's control), a frozen run of
another run's learned controllers, and the rules of claims 3 and 7 that read them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_cli import REPO, assert_user_error, run

from nfgrip_cli.build import load_controller, training_config
from nfgrip_cli.learn.hybrid import Hybrid
from nfgrip_cli.learn.online.params import HybridParams
from nfgrip_cli.repro import claims as cl
from nfgrip_cli.specs.training import TrainingSpec, check_training


def _spec(**kw: object) -> TrainingSpec:
    base = {"kind": "training", "name": "t", "method": "hybrid", "init": "table-5.1-supervised"}
    return TrainingSpec.model_validate(base | {"hybrid": {"prelabelled": "none"}} | kw)


def test_the_hybrid_learns_over_the_whole_rule_grid_from_the_printed_confidences() -> None:
    printed = load_controller("table-5.1-supervised").model
    cfg, _, _ = training_config(_spec())
    assert cfg.init.mask.all()  # every output set in every antecedent cell (Figure 5.9), not the 53 listed
    assert np.allclose(cfg.init.weights, printed.weights)  # the printed confidences, 0 where none is listed
    listed, _, _ = training_config(_spec(hybrid={"prelabelled": "none", "consequents": "listed"}))
    assert np.array_equal(listed.init.mask, printed.mask)  # the ablation: Table 5.1 (i)'s rule mask
    assert cfg.hyperparameters["hybrid"]["consequents"] == "all"


def test_reinforcement_keeps_its_init_file_grid() -> None:
    cfg, _, _ = training_config(_spec(method="reinforcement"))
    assert cfg.init.mask.sum() == 53


@pytest.mark.parametrize("init", ["table-5.1-supervised", "hierarchy-5.4-5.5"])
def test_start_uniform_knows_nothing_of_the_printed_table(init: str) -> None:
    cfg, _, _ = training_config(_spec(method="reinforcement", init=init, start="uniform"))
    for net in cfg.init.blocks:
        K = net.weights.shape[1]
        assert net.mask.all() and np.allclose(net.weights, 1.0 / K)


def test_each_learner_has_its_own_demonstrations() -> None:
    net = load_controller("table-5.1-supervised").model
    X = np.array([[10.0, 500.0]])
    hy = Hybrid(net, HybridParams(), 2, 0.017, [(X, np.array([1.0])), None])
    assert hy.bases[0][1].tolist() == [1.0] and hy.bases[1][1].shape == (0,)
    with pytest.raises(ValueError, match="2 pre-labelled sets for 3 learners"):
        Hybrid(net, HybridParams(), 3, 0.017, [(X, np.array([1.0])), None])


def test_start_is_for_the_on_line_methods() -> None:
    errors, _ = check_training(_spec(method="supervised", start="uniform"))
    assert [(p.loc, p.message) for p in errors] == [
        (
            "start",
            "start: uniform is read by methods reinforcement and hybrid, not supervised (its start: from_scratch)",
        )
    ]


@pytest.mark.parametrize(
    ("block", "fragment"),
    [
        ("hybrid:\n  consequents: some\n", "hybrid.consequents"),
        ("start: uniform\n", "start: start: uniform is read by methods reinforcement and hybrid, not supervised"),
    ],
)
def test_a_bad_hybrid_grid_or_start_in_a_training_file_is_one_line(tmp_path: Path, block: str, fragment: str) -> None:
    f = tmp_path / "t.yaml"
    f.write_text("kind: training\nname: t\nmethod: supervised\n" + block)
    r = run("validate", f)
    assert_user_error(r, fragment)
    assert len(r.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- claim 3's two comparators
def _held(*rows: list[int]) -> cl.RunOutcome:
    return cl.RunOutcome("x", held=np.array(rows, dtype=float))


def test_claim_3_reads_the_learned_supervised_table_as_a_control() -> None:
    sup = _held([1, 1], [0, 0])
    rl = _held([1, 1], [0, 0])
    hy = _held([1, 1], [1, 1])
    learned = _held([1, 1], [1, 1])  # the demonstrations' table holds as often: the advantage is theirs
    res = cl.decide("3", {"supervised": sup, "reinforcement": rl, "hybrid": hy, "supervised-learned": learned})
    assert res["verdict"] == "partly"
    last = res["conditions"][-1]
    assert not last["holds"] and not last["core"] and "learned from the same demonstrations" in last["text"]
    assert res["numbers"]["supervised_learned"] == 1.0 and "printed Table 5.1 (i)" in res["numbers"]["core_comparator"]
    without = cl.decide("3", {"supervised": sup, "reinforcement": rl, "hybrid": hy})  # nfgrip compare: no control
    assert without["verdict"] == "reproduced" and len(without["conditions"]) == 3


# ----------------------------------------------------------------------------- claim 7 from the uniform start
def _table(**kw: object) -> cl.TableComparison:
    base: dict[str, object] = {"title": "T", "learned": True, "rho": np.array([1.0, 1.0]), "rho_start": 1.0}
    return cl.TableComparison(**(base | kw))  # type: ignore[arg-type]


def test_claim_7_is_read_from_the_uniform_start() -> None:
    # learned from the printed table it ranks like it (rho 1): no evidence; from uniform confidences it does not
    c = cl.table_condition(_table(started_from_printed=True, rho_uniform=np.array([0.3, 0.5]), uniform_run="u"))
    assert not c.holds and c.value == 0.4 and "from the printed table: 1.00" in c.text
    good = cl.table_condition(_table(started_from_printed=True, rho_uniform=np.array([0.85, 0.9]), uniform_run="u"))
    assert good.holds
    none = cl.table_condition(_table(started_from_printed=True))
    assert not none.holds and "no control" in none.text
    scratch = cl.table_condition(_table(rho=np.array([0.9, 0.9]), rho_start=float("nan")))  # from scratch itself
    assert scratch.holds
    numbers = cl.claim_7([_table(started_from_printed=True, rho_uniform=np.array([0.3, 0.5]), uniform_run="u")])
    assert numbers["numbers"]["T"]["rho_uniform_median"] == 0.4 and numbers["numbers"]["T"]["rho_median"] == 1.0


def test_every_table_experiment_has_a_uniform_control() -> None:
    from nfgrip_cli.specs import load_spec

    for f in sorted((REPO / "experiments").glob("table-5.*.yaml")):
        spec = load_spec(f, expect="experiment").spec
        runs = {r.id: r for r in spec.runs}
        for t in spec.tables:
            assert t.run is not None
            if runs[t.run].method == "supervised":  # learned from scratch: its own control
                continue
            assert t.uniform_run is not None, (f.name, t.title)
            assert runs[t.uniform_run].start == "uniform"


def test_a_frozen_run_of_learned_controllers_runs_each_learners_own() -> None:
    """``frozen_trainer``: learner b runs controller b, greedy and frozen, exactly as that controller alone on
    seed b (the supervised comparator learned from seed b's demonstrations, through the interactions)."""
    import dataclasses

    from nfgrip_cli.build import setup_from_scenario
    from nfgrip_cli.experiments.compare import TraceRecorder, frozen_trainer, supervised_trainer
    from nfgrip_cli.learn.confidences import from_scratch
    from nfgrip_cli.learn.online.schedule import sensor_failure_schedule
    from nfgrip_cli.resources import resolve
    from nfgrip_cli.specs import load_spec

    setup = dataclasses.replace(
        setup_from_scenario(load_spec(resolve("sensor-failure", "scenarios"), expect="scenario").spec), duration_s=2.0
    )
    schedule = sensor_failure_schedule(setup)
    start = from_scratch(load_controller("table-5.1-supervised").model, consequents="all")
    hot = start.with_weights(np.tile(np.eye(8)[7], (20, 1)))  # every cell: VVL
    models, logs = frozen_trainer([hot, start])(start, schedule, 2, [5, 6], TraceRecorder(0.017))
    assert np.array_equal(models[0].weights, hot.weights) and np.array_equal(models[1].weights, start.weights)
    for b, (m, s) in enumerate([(hot, 5), (start, 6)]):
        _, alone = supervised_trainer()(m, schedule, 2, [s], TraceRecorder(0.017))
        assert [log.held[b] for log in logs] == [log.held[0] for log in alone]
        assert [log.failed_at_s[b] for log in logs] == [log.failed_at_s[0] for log in alone]
