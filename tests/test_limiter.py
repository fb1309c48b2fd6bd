"""The acceleration limiter's on-line learner (Section 5.6.4, controller (2) of Figure 5.21)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_garic import assert_gradient_matches_finite_differences
from typer.testing import CliRunner

from nfgrip_cli.build import load_controller, network_from_spec, setup_from_scenario
from nfgrip_cli.cli import app
from nfgrip_cli.learn.confidences import from_scratch
from nfgrip_cli.learn.limiter import train_limiter
from nfgrip_cli.learn.online.actor import BatchedActor
from nfgrip_cli.learn.online.params import LimiterParams
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec

runner = CliRunner()
LIM = load_controller("limiter-5.6")
# the standard pattern up to the end of its first acceleration block: the limit acts, the test stays short
SHORT = dataclasses.replace(
    setup_from_scenario(load_spec(resolve("standard", "scenarios"), expect="scenario").spec), duration_s=7.0
)


def test_the_limit_gradient_matches_finite_differences() -> None:
    net = LIM.limiter
    actor = BatchedActor(net, 2)
    X = np.array([[1500.0, 0.3], [900.0, 2.2]])  # force (mN), applied voltage (V)
    y, _ = actor.forward(X)
    assert y == pytest.approx([net.evaluate(*X[0]), net.evaluate(*X[1])], abs=1e-12)
    assert_gradient_matches_finite_differences(actor, X, None)


@pytest.mark.slow
def test_a_resumed_limiter_trial_is_the_uninterrupted_one() -> None:
    """The limiter runs on the loop GARIC runs on: its state round-trips through a checkpoint's arrays and a
    resumed trial equals an uninterrupted one, bit for bit."""
    from nfgrip_cli.learn.limiter import Limiter
    from nfgrip_cli.learn.online.checkpoint import state_arrays, state_from_arrays

    p = LimiterParams()
    sched = lambda i: SHORT  # noqa: E731
    whole = train_limiter([LIM.model] * 2, LIM.limiter, sched, 3, p, [3, 4])
    first = train_limiter([LIM.model] * 2, LIM.limiter, sched, 1, p, [3, 4])
    saved = state_from_arrays(Limiter([LIM.model] * 2, LIM.limiter, p), state_arrays(first.state))
    rest = train_limiter([LIM.model] * 2, LIM.limiter, sched, 2, p, [3, 4], state=saved, start=1)
    for k, v in state_arrays(whole.state).items():
        np.testing.assert_array_equal(v, state_arrays(rest.state)[k], err_msg=k)
    assert [lg.path_error_m_s.tolist() for lg in whole.logs[1:]] == [lg.path_error_m_s.tolist() for lg in rest.logs]


@pytest.mark.slow
def test_learners_are_reproducible_on_their_simplices_and_independent_of_the_batch() -> None:
    p = LimiterParams()
    sched = lambda i: SHORT  # noqa: E731
    a = train_limiter([LIM.model] * 3, LIM.limiter, sched, 2, p, [0, 1, 2])
    again = train_limiter([LIM.model] * 3, LIM.limiter, sched, 2, p, [0, 1, 2])
    for ma, mb in zip(a.models, again.models, strict=True):
        np.testing.assert_array_equal(ma.weights, mb.weights)
    for b, seed in enumerate([0, 1, 2]):
        alone = train_limiter([LIM.model], LIM.limiter, sched, 2, p, [seed])
        np.testing.assert_array_equal(a.models[b].weights, alone.models[0].weights)
        for la, lb in zip(a.logs, alone.logs, strict=True):
            assert la.reward[b] == lb.reward[0] and la.path_error_m_s[b] == lb.path_error_m_s[0]
    W = a.state.actor.W[0]
    mask = LIM.limiter.mask
    assert np.all(W >= 0) and np.all(W[:, ~mask] == 0)
    np.testing.assert_allclose(W.sum(axis=-1)[:, mask.any(axis=1)], 1.0, atol=1e-12)
    assert float(a.logs[-1].largest_change.max()) > 0  # it learned something
    # learners with distinct controller (1) objects (evaluated apart) get the same numbers
    copies = [dataclasses.replace(LIM.model) for _ in range(3)]
    apart = train_limiter(copies, LIM.limiter, sched, 2, p, [0, 1, 2])
    for ma, mb in zip(a.models, apart.models, strict=True):
        np.testing.assert_array_equal(ma.weights, mb.weights)


def test_the_reward_is_the_slip_reward_minus_the_path_cost() -> None:
    sched = lambda i: SHORT  # noqa: E731
    free = train_limiter([LIM.model], LIM.limiter, sched, 1, LimiterParams(path_cost=0.0), [0], learn=False)
    cost = train_limiter([LIM.model], LIM.limiter, sched, 1, LimiterParams(path_cost=2.0), [0], learn=False)
    f, c = free.logs[0], cost.logs[0]
    assert f.path_error_m_s[0] > 1.0  # Table 5.6 limits the arm in the block at 6 s
    assert c.reward[0] == pytest.approx(f.reward[0] - 2.0 * f.path_error_m_s[0], rel=1e-12)
    np.testing.assert_allclose(free.models[0].weights, LIM.limiter.weights, atol=1e-12)  # greedy: no change


def test_a_uniform_start_and_bad_parameters() -> None:
    uni = from_scratch(LIM.limiter, "uniform", consequents="all")
    res = train_limiter([LIM.model], uni, lambda i: SHORT, 1, LimiterParams(), [4])
    assert res.models[0].mask.all()
    with pytest.raises(Exception, match="path_cost"):
        LimiterParams(path_cost=-1.0)
    with pytest.raises(Exception, match="controllers"):
        train_limiter([LIM.model], uni, lambda i: SHORT, 1, LimiterParams(), [1, 2])


@pytest.mark.slow
def test_the_cli_learns_a_limiter_rule_base_that_runs(tmp_path: Path) -> None:
    repo = Path(__file__).resolve().parents[1]
    cfg = tmp_path / "lim.yaml"
    spec = yaml.safe_load((repo / "training" / "limiter-standard.yaml").read_text())
    spec["init"] = str(repo / "controllers" / "limiter-5.6.yaml")
    spec["reinforcement"]["interaction_s"] = 7.0
    cfg.write_text(yaml.safe_dump(spec))
    args = ["train", "--config", str(cfg), "--interactions", "2", "--seed", "1"]
    out, out2, log = tmp_path / "learned.yaml", tmp_path / "sub" / "learned.yaml", tmp_path / "log.csv"
    r = runner.invoke(app, [*args, "--out", str(out), "--log", str(log)])
    assert r.exit_code == 0, r.output
    out2.parent.mkdir()
    r = runner.invoke(app, [*args, "--out", str(out2)])
    assert r.exit_code == 0, r.output
    assert out.read_bytes() == out2.read_bytes()  # the same seed, the same bytes
    doc = yaml.safe_load(out.read_text())
    assert doc["kind"] == "rulebase" and doc["output"]["unit"] == "m/s^2" and len(doc["rules"]) == 32
    prov = doc["provenance"]
    assert prov["method"] == "limiter" and prov["init"] == "limiter-5.6" and prov["interactions"] == 2
    assert prov["hyperparameters"]["limiter"]["path_cost"] == 0.5
    assert len(log.read_text().splitlines()) == 3
    # --from-scratch starts controller (2) uniform over every output set; --eta is the limiter's actor rate
    uni = tmp_path / "uniform.yaml"
    r = runner.invoke(app, [*args, "--from-scratch", "--eta", "0.2", "--out", str(uni)])
    assert r.exit_code == 0, r.output
    prov_u = yaml.safe_load(uni.read_text())["provenance"]
    assert prov_u["start"] == "uniform" and prov_u["hyperparameters"]["limiter"]["eta"] == 0.2
    # the learned table is controller (2) of a limiter file that runs in closed loop
    ctrl = tmp_path / "ctrl.yaml"
    ctrl.write_text(
        yaml.safe_dump(
            {"kind": "limiter", "name": "learned", "controller": "hierarchy-5.4-5.5", "limiter": "learned.yaml"}
        )
    )
    sim = runner.invoke(app, ["simulate", "-r", str(ctrl), "-s", "standard", "--json"])
    assert sim.exit_code == 0, sim.output


def test_the_cli_refuses_a_start_that_is_not_a_limiter(tmp_path: Path) -> None:
    out = tmp_path / "x.yaml"
    for init, what in (("table-5.6", "not a rulebase"), ("hierarchy-5.4-5.5", "not a hierarchy")):
        r = runner.invoke(
            app, ["train", "--method", "limiter", "--init", init, "--interactions", "1", "--out", str(out)]
        )
        assert r.exit_code == 2 and "kind: limiter file" in r.output and what in r.output, r.output
    r = runner.invoke(app, ["train", "--method", "limiter", "--momentum", "0.5", "--out", str(out)])
    assert r.exit_code == 2 and "--momentum" in r.output
    r = runner.invoke(app, ["train", "--method", "limiter", "--resume", str(out), "--out", str(out)])
    assert r.exit_code == 2 and "no such file" in r.output  # a limiter resumes like any on-line learner
    assert not out.exists()


@pytest.mark.parametrize("which", ["flat", "hierarchy"])
def test_stacked_evaluation_of_many_models_is_each_model_alone_bit_for_bit(which: str) -> None:
    """Controllers (1) of one structure, each with its own confidences, evaluated as one batch
    (StackedForward, as the limiter's Voltage does) give what exact_forward gives each alone."""
    from nfgrip_cli.fuzzy.hierarchy import Hierarchy
    from nfgrip_cli.learn.limiter import Voltage
    from nfgrip_cli.sim.controllers import StackedForward, exact_forward

    def net(name: str):  # type: ignore[no-untyped-def]
        return network_from_spec(load_spec(resolve(name, "rulebases"), expect="rulebase").spec)

    base = net("table-5.3") if which == "flat" else Hierarchy(net("table-5.4"), net("table-5.5"))
    rng = np.random.default_rng(3)
    models = []
    for _ in range(5):
        blocks = [w * rng.uniform(0.0, 2.0, w.shape) for w in base.weight_blocks]
        models.append(base.with_weight_blocks(blocks))
    X = np.stack([rng.uniform(-5, 90, 5), rng.uniform(-100, 2700, 5), rng.uniform(-25, 25, 5)], axis=1)
    got = StackedForward(models)(X)
    for b, m in enumerate(models):
        assert got[b].tobytes() == exact_forward(m, X[b : b + 1])[0].tobytes()
    # two structures in one Voltage: each learner still gets its own model's bits
    other = net("table-5.3") if which == "hierarchy" else Hierarchy(net("table-5.4"), net("table-5.5"))
    assert tuple(other.input_names) == tuple(base.input_names)
    mixed = [models[0], other, models[1]]
    signals = {n: X[:3, i] for i, n in enumerate(base.input_names)}
    v = Voltage(mixed)(signals)
    assert len(Voltage(mixed).groups) == 2
    for b, m in enumerate(mixed):
        assert v[b].tobytes() == exact_forward(m, X[b : b + 1])[0].tobytes()
    with pytest.raises(Exception, match="differ in more than their confidences"):
        StackedForward([models[0], other])
