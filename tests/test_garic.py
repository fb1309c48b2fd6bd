"""GARIC (Section 5.4.2): the batched actor and critic against naive references, and the learners' invariants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nfgrip_cli.build import network_from_spec, setup_from_scenario
from nfgrip_cli.fuzzy.hierarchy import Hierarchy
from nfgrip_cli.learn.garic import loop_constants, train_garic
from nfgrip_cli.learn.online.actor import BatchedActor
from nfgrip_cli.learn.online.critic import Critic
from nfgrip_cli.learn.online.params import GaricParams
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule
from nfgrip_cli.resources import resolve
from nfgrip_cli.specs import load_spec


def net(name: str):  # type: ignore[no-untyped-def]
    return network_from_spec(load_spec(resolve(name, "rulebases"), expect="rulebase").spec)


def scenario(name: str):  # type: ignore[no-untyped-def]
    return setup_from_scenario(load_spec(resolve(name, "scenarios"), expect="scenario").spec)


FEASIBLE = GaricParams(
    reinforcement_sign="garic",
    sgn="garic",
    gamma=float(np.exp(-0.017 / 0.5)),
    beta1=0.05,
    beta2=0.05,
    eta=0.1,
    actor="output",
    trace_s=0.3,
    sigma0_v=0.25,
    sigma_max=2.0,
    rhat_clip=2.0,
    hold_s=0.1,
)


def test_the_batched_actor_is_the_rule_model_with_per_learner_confidences() -> None:
    model = net("table-5.1-supervised")
    rng = np.random.default_rng(0)
    actor = BatchedActor(model, 3)
    actor.W[0] = actor.W[0] * rng.uniform(0.5, 1.5, actor.W[0].shape)  # three different tables
    X = np.stack([rng.uniform(0, 80, 3), rng.uniform(0, 2500, 3)], axis=1)
    u, (g,) = actor.forward(X)
    for b in range(3):
        alone = model.with_weights(actor.W[0][b])
        assert u[b] == pytest.approx(alone.forward(X[b : b + 1])[0], abs=1e-12)
        np.testing.assert_allclose(g[b], alone.grad_weights(X[b : b + 1])[0], atol=1e-12)
    # a learner's numbers do not depend on the others in the batch
    one = BatchedActor(model, 1)
    one.W[0] = actor.W[0][1:2].copy()
    u1, (g1,) = one.forward(X[1:2])
    assert u1[0] == u[1] and np.array_equal(g1[0], g[1])


def assert_gradient_matches_finite_differences(actor: BatchedActor, X: np.ndarray, per_block: int | None) -> None:
    """``actor.forward``'s d output / d confidences against central differences, for every learner of the
    batch and the first ``per_block`` listed confidences of each block (None: all)."""
    u, grads = actor.forward(X)
    h = 1e-6
    for i, W in enumerate(actor.W):
        for idx in [tuple(a) for a in np.argwhere(actor.masks[i])[:per_block]]:
            for b in range(len(X)):
                saved = W[(b, *idx)]
                W[(b, *idx)] = saved + h
                up = actor.forward(X)[0][b]
                W[(b, *idx)] = saved - h
                down = actor.forward(X)[0][b]
                W[(b, *idx)] = saved
                assert grads[i][(b, *idx)] == pytest.approx((up - down) / (2 * h), abs=1e-6)
    assert u.shape == (len(X),)


def test_the_hierarchy_actor_gradient_matches_finite_differences() -> None:
    actor = BatchedActor(Hierarchy(net("table-5.4"), net("table-5.5")), 2)
    assert_gradient_matches_finite_differences(actor, np.array([[12.3, 900.0, 4.1], [3.3, 1900.0, -7.7]]), 6)


def test_the_critic_update_is_the_chapters_three_formulas() -> None:
    rng = np.random.default_rng(4)
    c = Critic.new(("slip", "force", "voltage"), 5, 0.1, [rng])
    x = rng.uniform(0, 1, (1, 3))
    v, y = c.value(x)
    # v = b.x + c.sig(a^T x), by hand
    hid = 1 / (1 + np.exp(-(x[0] @ c.a[0])))
    assert v[0] == pytest.approx(x[0] @ c.b[0] + hid @ c.c[0], abs=1e-12)
    a0, b0, c0 = c.a.copy(), c.b.copy(), c.c.copy()
    for sgn in ("chapter", "garic"):
        c.a, c.b, c.c = a0.copy(), b0.copy(), c0.copy()
        p = loop_constants(dataclasses.replace(GaricParams(), sgn=sgn)).critic
        c.update(np.array([0.3]), x, y, p, np.array([True]))
        s = (c0[0] > 0).astype(float) if sgn == "chapter" else np.sign(c0[0])
        for i in range(3):
            for j in range(5):
                want = a0[0, i, j] + 0.68 * 0.3 * y[0, j] * (1 - y[0, j]) * s[j] * x[0, i]
                assert c.a[0, i, j] == pytest.approx(want, abs=1e-15)
        np.testing.assert_allclose(c.b[0], b0[0] + 0.45 * 0.3 * x[0], atol=1e-15)
        np.testing.assert_allclose(c.c[0], c0[0] + 0.45 * 0.3 * y[0], atol=1e-15)
    # dv/du by finite differences on the voltage input (normalised by 1/10)
    xp, xm = x.copy(), x.copy()
    xp[0, 2] += 1e-6
    xm[0, 2] -= 1e-6
    fd = (c.value(xp)[0][0] - c.value(xm)[0][0]) / 2e-6 / 10.0
    assert c.dv_du(x, c.value(x)[1], 2)[0] == pytest.approx(fd, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize(
    "params",
    [GaricParams(), FEASIBLE, dataclasses.replace(FEASIBLE, pairing="current"), GaricParams(pairing="current")],
    ids=["chapter", "feasible", "feasible-current", "chapter-current"],
)
def test_learning_keeps_every_rule_on_its_simplex_and_is_reproducible(params: GaricParams) -> None:
    model = net("table-5.1-supervised")
    fail = dataclasses.replace(scenario("sensor-failure"), duration_s=6.0)
    a = train_garic(model, sensor_failure_schedule(fail), 3, params, [0, 1, 2])
    b = train_garic(model, sensor_failure_schedule(fail), 3, params, [0, 1, 2])
    alone = train_garic(model, sensor_failure_schedule(fail), 3, params, [1])
    for W in a.state.actor.W:
        assert np.all(W >= 0) and np.all(W <= 1)
        assert np.all(W[:, ~model.mask] == 0)
        np.testing.assert_allclose(W.sum(axis=-1)[:, model.mask.any(axis=1)], 1.0, atol=1e-12)
    for ma, mb in zip(a.models, b.models, strict=True):
        np.testing.assert_array_equal(ma.weights, mb.weights)
    # a learner's result does not depend on the learners beside it
    np.testing.assert_array_equal(a.models[1].weights, alone.models[0].weights)
    assert any(float(log.largest_change.max()) > 0 for log in a.logs)
    assert len(a.logs) == 3 and a.logs[0].held.shape == (3,)


@pytest.mark.slow
def test_a_resumed_trial_equals_an_uninterrupted_one() -> None:
    model = net("table-5.1-supervised")
    fail = dataclasses.replace(scenario("sensor-failure"), duration_s=6.0)
    sched = sensor_failure_schedule(fail)
    whole = train_garic(model, sched, 3, FEASIBLE, [5, 6])
    first = train_garic(model, sched, 2, FEASIBLE, [5, 6])
    rest = train_garic(model, sched, 1, FEASIBLE, [5, 6], state=first.state, start=2)
    for a, b in zip(whole.models, rest.models, strict=True):
        np.testing.assert_array_equal(a.weights, b.weights)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 3), st.integers(1, 6), st.integers(2, 8), st.integers(0, 2**31 - 1))
def test_the_row_projector_is_project_simplex_bit_for_bit(batch: int, rows: int, width: int, seed: int) -> None:
    """The actor's projector repeats project_simplex's arithmetic (and skips unchanged rows): pinned here, over
    two blocks of different widths, a sequence of calls that change some rows, and awkward values."""
    from nfgrip_cli.learn.confidences import project_simplex
    from nfgrip_cli.learn.online.actor import RowProjector

    rng = np.random.default_rng(seed)
    masks = [rng.random((rows, width)) < 0.7, rng.random((rows + 1, max(2, width // 2))) < 0.7]
    proj = RowProjector(masks, batch)
    xs = [rng.normal(size=(batch, *m.shape)) for m in masks]
    special = np.array([0.0, -0.0, 1e300, -1e300, np.inf, -np.inf, np.nan, 1e-300])
    for step in range(4):
        if step:
            for x in xs:  # change a few entries (some rows stay bit for bit the same)
                idx = rng.random(x.shape) < 0.15
                x[idx] = rng.choice(special, size=int(idx.sum())) if step == 3 else rng.normal(size=int(idx.sum()))
        with np.errstate(invalid="ignore", over="ignore"):  # inf - inf and 1e300 sums, in both alike
            got = proj([x.copy() for x in xs])
            wants = [project_simplex(x, np.broadcast_to(m, x.shape)) for x, m in zip(xs, masks, strict=True)]
        for g, want in zip(got, wants, strict=True):
            assert g.shape == want.shape and g.tobytes() == want.tobytes()


def test_current_pairing_credits_this_periods_perturbation() -> None:
    """With ``pairing: current`` the first update of a trial already moves the rows that fired in the
    period the TD error scores; with ``previous`` the update of the same period uses the period before."""
    model = net("table-5.1-supervised")
    fail = dataclasses.replace(scenario("sensor-failure"), duration_s=0.1)
    prev = train_garic(model, sensor_failure_schedule(fail), 1, FEASIBLE, [3])
    cur = train_garic(model, sensor_failure_schedule(fail), 1, dataclasses.replace(FEASIBLE, pairing="current"), [3])
    assert not np.array_equal(prev.state.trace[0], cur.state.trace[0])
    with pytest.raises(Exception, match="pairing"):
        GaricParams(pairing="next")  # type: ignore[arg-type]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1), st.booleans()), min_size=1, max_size=12),
    st.floats(0, 0.5),
)
def test_hybrid_transfer_rules_against_their_definitions(cells: list[tuple[float, float, bool]], thr: float) -> None:
    from nfgrip_cli.learn.hybrid import transfer

    asn = np.array([c[0] for c in cells])
    sln = np.array([c[1] for c in cells])
    mask = np.array([c[2] for c in cells])
    for rule in ("chapter", "replace", "step"):
        new, moved = transfer(asn, sln, mask, rule, thr)
        for k, (a, s, m) in enumerate(cells):  # one confidence at a time
            if not m:
                assert new[k] == a and not moved[k]
            elif rule == "step":
                want = a + min(max(s - a, -thr), thr)
                assert new[k] == pytest.approx(want, abs=1e-15) and abs(new[k] - a) <= thr + 1e-15
                assert moved[k] == (new[k] != a)
            else:
                ok = (1 - thr) * s < a < (1 + thr) * s if rule == "chapter" else abs(a - s) <= thr * abs(s)
                assert moved[k] == ok
                assert new[k] == ((0.95 * s if rule == "chapter" else s) if ok else a)
