"""The compiled actor kernels (learn/kernels.py) against the numpy code they stand in for, bit for bit."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_garic import FEASIBLE, net, scenario
from test_supervised import repeated_data, small_data, small_net

from nfgrip_cli.fuzzy.defuzz import Defuzzifier
from nfgrip_cli.fuzzy.hierarchy import Hierarchy
from nfgrip_cli.learn import supervised
from nfgrip_cli.learn.confidences import from_scratch, project
from nfgrip_cli.learn.garic import Garic, train_garic
from nfgrip_cli.learn.online import actor as online_actor
from nfgrip_cli.learn.online.actor import BatchedActor
from nfgrip_cli.learn.online.checkpoint import state_arrays
from nfgrip_cli.learn.online.loop import OnlineState, new_state
from nfgrip_cli.learn.online.params import GaricParams
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule
from nfgrip_cli.seeding import streams

kernels = pytest.importorskip("nfgrip_cli.learn.kernels")


ELIGIBILITY = FEASIBLE  # the eligibility alternatives (training/reinforcement-eligibility.yaml)
SPECIAL = [0.0, -0.0, 1e300, -1e300, np.inf, -np.inf, np.nan, 1e-300, 5e-324]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(allow_nan=False, allow_infinity=False, width=64), st.sampled_from(SPECIAL)), max_size=700
    )
)
def test_pairwise_sum_is_numpys_add_reduce(values: list[float]) -> None:
    a = np.array(values, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        want = np.add.reduce(a)
    got = kernels.pairwise_sum(a)
    if np.isnan(want):  # inf - inf: which NaN (its sign bit) is the hardware's, not the order's
        assert np.isnan(got)
    else:
        assert np.array([got]).tobytes() == np.array([want]).tobytes()


@settings(max_examples=300, deadline=None)
@given(st.integers(2, 8), st.integers(0, 2**31 - 1), st.booleans())
def test_project_row_is_the_numpy_projection(width: int, seed: int, awkward: bool) -> None:
    """One padded row, as the actor's projector projects it (``project_rows``), including NaN, inf, huge."""
    rng = np.random.default_rng(seed)
    m = rng.random(width) < 0.7
    m[rng.integers(width)] = True
    x = rng.normal(size=width) * 10.0 ** rng.integers(-3, 3, width)
    if awkward:
        pick = rng.random(width) < 0.3
        x[pick] = rng.choice(np.array(SPECIAL), size=int(pick.sum()))
    valid = np.arange(width) < m.sum()
    with np.errstate(invalid="ignore", over="ignore"):
        want = online_actor.project_rows(x[None].copy(), m[None], valid[None])[0]
    out, u = np.zeros(width), np.zeros(width)
    kernels.project_row(x.copy(), m, int(m.sum()), out, u)
    assert out.tobytes() == want.tobytes()


def _models():  # type: ignore[no-untyped-def]
    return [net("table-5.1-supervised"), net("table-5.3"), Hierarchy(net("table-5.4"), net("table-5.5"))]


@pytest.mark.parametrize("which", [0, 1, 2])
def test_the_compiled_forward_and_update_are_the_numpy_ones(which: int) -> None:
    """Random confidences on the simplices, random inputs (in and beyond the ranges), both actor rules."""
    model = _models()[which]
    rng = np.random.default_rng(which)
    for mode in (0, 1):
        ref_state = new_state(Garic(model, ELIGIBILITY), [np.random.default_rng(0)])
        ref_state.actor.compiled = False  # the reference: numpy
        for i, w in enumerate(ref_state.actor.W):
            w = w * rng.uniform(0.2, 1.8, w.shape)
            ref_state.actor.W[i] = project(w, np.broadcast_to(ref_state.actor.masks[i], w.shape))
        jit_state = OnlineState(BatchedActor(model, 1), ref_state.critic, [e.copy() for e in ref_state.trace])
        jit_state.actor.W = [w.copy() for w in ref_state.actor.W]
        ref = online_actor.NumpyOneActor(ref_state)
        jit = online_actor.CompiledOneActor(jit_state, kernels, value_actor=mode == 0)
        lo = np.array([-10.0, -300.0, -40.0])
        hi = np.array([90.0, 2800.0, 40.0])
        n = len(model.input_names)
        for step in range(40):
            values = rng.uniform(lo[:n], hi[:n]).tolist()
            f_ref, f_jit = ref.forward(values), jit.forward(values)
            assert np.float64(f_ref).tobytes() == np.float64(f_jit).tobytes()
            if step:
                a, b, c = (0.75, float(rng.normal()), 0.75) if mode == 0 else (0.945, float(rng.normal()), 0.2)
                learning = bool(rng.random() < 0.9)
                assert ref.learn(mode, a, b, c, learning) == jit.learn(mode, a, b, c, learning)
            ref.shift()
            jit.shift()
        jit.finish()
        for w_ref, w_jit in zip(ref_state.actor.W, jit_state.actor.W, strict=True):
            assert w_ref.tobytes() == w_jit.tobytes()
        if mode == 1:
            for e_ref, e_jit in zip(ref_state.trace, jit_state.trace, strict=True):
                assert e_ref.tobytes() == e_jit.tobytes()


def _trial_bytes(model, params, monkeypatch, jit: bool, seeds=(4,)) -> list[bytes]:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("NFGRIP_NO_JIT", "0" if jit else "1")
    fail = dataclasses.replace(scenario("sensor-failure"), duration_s=3.0)
    res = train_garic(model, sensor_failure_schedule(fail), 3, params, list(seeds))
    out = [w.tobytes() for m in res.models for w in m.weight_blocks]
    out += [v.tobytes() for v in state_arrays(res.state).values()]
    for log in res.logs:
        out += [np.asarray(getattr(log, f.name)).tobytes() for f in dataclasses.fields(log) if f.name != "weights"]
    return out


@pytest.mark.slow
@pytest.mark.parametrize(
    "params",
    [GaricParams(), ELIGIBILITY, dataclasses.replace(ELIGIBILITY, pairing="current")],
    ids=["chapter", "eligibility", "eligibility-current"],
)
def test_one_learner_learns_the_same_with_and_without_the_compiled_kernels(params, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    for model in (net("table-5.1-supervised"), Hierarchy(net("table-5.4"), net("table-5.5"))):
        for seeds in ((4,), (4, 5, 6)):  # one learner (online/scalar.py) and a batch (BatchedActor on the kernels)
            jit = _trial_bytes(model, params, monkeypatch, True, seeds)
            assert jit == _trial_bytes(model, params, monkeypatch, False, seeds)


def test_without_numba_the_numpy_actor_is_used(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.delenv("NFGRIP_NO_JIT", raising=False)
    state = new_state(Garic(net("table-5.1-supervised"), GaricParams()), [streams(0)["exploration"]])
    assert isinstance(online_actor.one_actor(state, True), online_actor.CompiledOneActor)
    import nfgrip_cli.learn as package

    with monkeypatch.context() as m:  # the import fails, as it does without numba
        m.delattr(package, "kernels")
        m.setitem(sys.modules, "nfgrip_cli.learn.kernels", None)
        assert isinstance(online_actor.one_actor(state, True), online_actor.NumpyOneActor)
    monkeypatch.setenv("NFGRIP_NO_JIT", "1")
    assert isinstance(online_actor.one_actor(state, True), online_actor.NumpyOneActor)


@pytest.mark.parametrize("which", [0, 2])
def test_a_batch_on_the_kernels_is_the_numpy_batch(which: int) -> None:
    """BatchedActor.forward and update for B = 4 on the kernels against the numpy code, some learners inactive."""
    model = _models()[which]
    rng = np.random.default_rng(10 + which)
    ref, jit = BatchedActor(model, 4), BatchedActor(model, 4)
    ref.compiled, jit.compiled = False, True
    for i, w in enumerate(ref.W):
        w = project(w * rng.uniform(0.2, 1.8, w.shape), np.broadcast_to(ref.masks[i], w.shape))
        ref.W[i], jit.W[i] = w, w.copy()
    n = len(model.input_names)
    for _ in range(20):
        X = rng.uniform([-10.0, -300.0, -40.0][:n], [90.0, 2800.0, 40.0][:n], size=(4, n))
        (f_ref, g_ref), (f_jit, g_jit) = ref.forward(X), jit.forward(X)
        assert f_ref.tobytes() == f_jit.tobytes()
        for a, b in zip(g_ref, g_jit, strict=True):
            assert a.shape == b.shape and np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
        deltas = [0.3 * rng.normal(size=w.shape) for w in ref.W]
        active = rng.random(4) < 0.75
        ref.update(deltas, active)
        jit.update(deltas, active)
        for a, b in zip(ref.W, jit.W, strict=True):
            assert a.tobytes() == b.tobytes()


# ----------------------------------------------------------------------------- each kernel against its owner


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 40), st.integers(1, 8), st.integers(0, 2**31 - 1), st.booleans(), st.booleans())
def test_output_and_grad_is_the_defuzzifiers(cells: int, width: int, seed: int, clip: bool, dark: bool) -> None:
    """``kernels.output_and_grad`` against ``Defuzzifier.output_and_grad`` of one point, byte for byte:
    random firing (some cells dark, or none firing at all), confidences, masks, areas, centres and clip."""
    rng = np.random.default_rng(seed)
    mask = rng.random((cells, width)) < 0.7
    W = np.where(mask, rng.random((cells, width)), 0.0)
    F = rng.random(cells) * (rng.random(cells) < 0.5)
    if dark:
        F[:] = 0.0
    areas, centres = rng.uniform(0.1, 3.0, width), rng.normal(size=width) * 10.0
    fallback = float(rng.normal())
    rng_out = (-1.5, 2.5) if clip else None
    want_y, want_g = Defuzzifier(centres, areas, fallback, rng_out).output_and_grad(F[None], W[None], mask)
    g, tmp = np.full((cells, width), np.nan), np.zeros(width + 2 * cells)
    lo, hi = rng_out if rng_out is not None else (0.0, 0.0)
    y = kernels.output_and_grad(F, W, 0, cells, width, mask, areas, centres, fallback, clip, lo, hi, g, tmp)
    assert np.float64(y).tobytes() == want_y.tobytes()
    assert g.tobytes() == want_g[0].tobytes()


@pytest.mark.parametrize("which", [0, 1, 2])
def test_firing_is_the_networks(which: int) -> None:
    """``kernels.firing`` of every block against ``FuzzyNetwork.firing``, byte for byte, in and beyond the ranges."""
    model = _models()[which]
    actor = BatchedActor(model, 1)
    lay = online_actor._KernelLayout(actor)
    first, n_inputs, *sets = lay.before_w
    rng = np.random.default_rng(which)
    n = len(model.input_names)
    for _ in range(200):
        values = rng.uniform([-10.0, -300.0, -40.0][:n], [90.0, 2800.0, 40.0][:n])
        for b, (block, cols) in enumerate(zip(actor.nets, actor._columns, strict=True)):
            F = np.full(lay.P, np.nan)
            P = kernels.firing(values, first[b], n_inputs[b], *sets, F)
            assert F[:P].tobytes() == block.firing(values[None, cols])[0].tobytes()


SCALARS = st.one_of(st.floats(-1e6, 1e6), st.sampled_from(SPECIAL))


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(SCALARS, SCALARS, st.booleans(), st.integers(0, 2**31 - 1))
def test_combine_is_the_hierarchys(va: float, yb: float, clip: bool, seed: int) -> None:
    """``kernels.combine`` and ``combine_grad`` against ``Hierarchy.combine`` and ``combine_grad`` of one point
    (and ``combine_one``, the scalar form)."""
    h = Hierarchy(net("table-5.4"), net("table-5.5"), (-5.0, 5.0) if clip else None)
    lay = online_actor._KernelLayout(BatchedActor(h, 1))
    rng = np.random.default_rng(seed)
    ga, gb = rng.normal(size=(1, *h.a.weights.shape)), rng.normal(size=(1, *h.b.weights.shape))
    outputs = (np.array([va]), np.array([yb]))
    with np.errstate(all="ignore"):
        want_v = h.combine(outputs)
        want_a, want_b = h.combine_grad(outputs, (ga, gb))
        v = kernels.combine(va, yb, h.scale, clip, -5.0, 5.0)
        g = np.zeros((int(lay.rows[-1]), lay.K))
        g[lay.rows[0] : lay.rows[1], : lay.widths[0]] = ga[0]
        g[lay.rows[1] : lay.rows[2], : lay.widths[1]] = gb[0]
        kernels.combine_grad(g, lay.rows, lay.widths, va, yb, h.scale)
    assert np.float64(v).tobytes() == want_v.tobytes()
    assert np.ascontiguousarray(g[lay.rows[0] : lay.rows[1], : lay.widths[0]]).tobytes() == want_a[0].tobytes()
    assert np.ascontiguousarray(g[lay.rows[1] : lay.rows[2], : lay.widths[1]]).tobytes() == want_b[0].tobytes()
    assert np.float64(h.combine_one(va, yb)).tobytes() == want_v.tobytes()  # the scalar form, evaluate's


# ----------------------------------------------------------------------------- the supervised learner's epoch


def _sln_problem(seed: int, n: int, clip: bool, dark: bool, points: int = 0):  # type: ignore[no-untyped-def]
    """A random network (some cells uncovered, random centres and areas, a fallback, maybe an output clip)
    and ``n`` rows in and beyond its ranges (``dark``: some rows fire no covered cell); with ``points``,
    drawn from that many distinct inputs (rows that share their firing)."""
    rng = np.random.default_rng(seed)
    base = small_net(rng, areas=bool(seed % 2), uncovered=dark)
    net = dataclasses.replace(
        base, output_range=(0.5, 3.0) if clip else None, fallback=float(rng.normal())
    ).with_weights(base.weights)
    X, y = repeated_data(rng, n, points) if points else small_data(rng, n)
    return rng, net, X, y


@settings(max_examples=150, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(1, 300),
    st.integers(0, 20),
    st.booleans(),
    st.booleans(),
    st.sampled_from(["simplex", "random", "special"]),
)
def test_grouped_descent_on_the_kernel_is_the_numpy_descent(
    seed: int, n: int, points: int, clip: bool, dark: bool, weights: str
) -> None:
    """``_Groups.descent`` (the batch epoch over the distinct firing rows) on ``kernels.grouped_descent``
    against its numpy code, byte for byte: MSE and gradient, for rows that group or not, confidences on
    their simplices, off them, or with NaN, infinite, huge, tiny and signed-zero entries."""
    rng, net, X, y = _sln_problem(seed, n, clip, dark, points)
    W = net.weights
    if weights != "simplex":
        W = rng.normal(size=W.shape) * 10.0 ** rng.integers(-3, 3)
    if weights == "special":
        W[rng.random(W.shape) < 0.15] = rng.choice(np.array(SPECIAL))
    with np.errstate(all="ignore"):
        mse_np, g_np = supervised._Groups(net, X, y).descent(W)
        mse_k, g_k = supervised._Groups(net, X, y, kernels).descent(W)
    assert np.float64(mse_k).tobytes() == np.float64(mse_np).tobytes()
    assert g_k.tobytes() == g_np.tobytes()


def test_groups_are_the_distinct_firing_rows() -> None:
    """The grouping: one group per distinct firing row, in the order of first appearance, with each group's
    row count, mean target and the targets' squares about the means."""
    _, net, X, y = _sln_problem(5, 500, False, True, 9)
    F = net.firing(X)
    grp = supervised._Groups(net, X, y)
    firsts = sorted(np.unique(F, axis=0, return_index=True)[1])
    assert grp.FgT.tobytes() == np.ascontiguousarray(F[firsts].T).tobytes()
    which = [np.nonzero((row == F).all(axis=1))[0] for row in F[firsts]]
    assert grp.count.tolist() == [len(w) for w in which] and sum(grp.count) == 500
    np.testing.assert_allclose(grp.mean, [y[w].mean() for w in which], rtol=1e-14)
    np.testing.assert_allclose(grp.resid, 0.0, atol=1e-12)
    want = sum(((y[w] - y[w].mean()) ** 2).sum() for w in which)
    np.testing.assert_allclose(grp.square_sum, want, rtol=1e-13)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(1e-6, 2.0), st.floats(0.0, 0.99), st.booleans())
def test_delta_step_is_the_numpy_step(seed: int, eta: float, momentum: float, awkward: bool) -> None:
    """``kernels.delta_step`` against ``_Step``'s numpy code (``project_simplex`` of ``W + eta g + m v``, and
    the change applied), byte for byte, including NaN, infinite and huge steps."""
    rng, net, _, _ = _sln_problem(seed, 1, False, bool(seed % 3))
    W, g, v = net.weights, rng.normal(size=net.weights.shape), rng.normal(size=net.weights.shape) * 0.1
    if awkward:
        g[rng.random(g.shape) < 0.2] = rng.choice(np.array(SPECIAL))
    p = supervised.SupervisedParams(eta=eta, momentum=momentum)
    with np.errstate(all="ignore"):
        want = supervised._Step(p, net)(W, g, v, eta)
        got = supervised._Step(p, net, kernels)(W, g, v, eta)
    assert got[0].tobytes() == want[0].tobytes()
    assert got[1].tobytes() == want[1].tobytes()


@pytest.mark.parametrize("adaptive", [True, False])
@pytest.mark.parametrize("clip", [False, True])
def test_train_supervised_is_the_same_with_and_without_the_kernels(adaptive: bool, clip: bool, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Batch training (``train_supervised``) on the kernels and on numpy (``NFGRIP_NO_JIT=1``): the same
    confidences, MSE history and epochs, byte for byte; and the kernels are what the first one ran."""
    _, net, X, y = _sln_problem(3, 400, clip, True, 30)
    p = supervised.SupervisedParams(target_mse=0.0, max_epochs=80, adaptive=adaptive)
    start = from_scratch(net, consequents="listed")
    calls = []
    compiled = kernels.grouped_descent

    def counted(*args):  # type: ignore[no-untyped-def]
        calls.append(1)
        return compiled(*args)

    runs = []
    for jit in (True, False):
        monkeypatch.setenv("NFGRIP_NO_JIT", "0" if jit else "1")
        with monkeypatch.context() as m:
            m.setattr(kernels, "grouped_descent", counted if jit else compiled)
            res = supervised.train_supervised(start, X, y, p)
        runs.append((res.network.weights.tobytes(), res.history.tobytes(), res.epochs, res.final_mse))
    assert len(calls) == 81  # the start and every epoch ran on the kernels
    assert runs[0] == runs[1]
