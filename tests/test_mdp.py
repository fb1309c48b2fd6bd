"""kind: mdp — the shipped graph, refused variants, value iteration, `nfgrip mdp solve`, and the MDP reward
in closed loop on the simulator."""

from __future__ import annotations

import dataclasses
import itertools
import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from test_cli import assert_user_error, make_runner, run

from nfgrip_cli.build import mdp_from_spec, network_from_spec, setup_from_scenario
from nfgrip_cli.errors import InputError
from nfgrip_cli.learn.mdp import (
    FIXED,
    GRIP,
    MDP,
    OK_FORM,
    RELEASE,
    TIMED,
    Classifier,
    MdpReward,
    value_iteration,
)
from nfgrip_cli.plant.gripper import CRUSHING, NOT_TOUCHING, OK, SLIPPING
from nfgrip_cli.resources import resolve, shipped_names
from nfgrip_cli.sim.controllers import NetworkController
from nfgrip_cli.sim.rollout import Sim
from nfgrip_cli.specs import load_spec

REPO = Path(__file__).resolve().parent.parent
SHIPPED = REPO / "mdp" / "mdp-gripper.yaml"
TEXT = SHIPPED.read_text(encoding="utf-8")


runner = make_runner()


def shipped_mdp() -> MDP:
    return mdp_from_spec(load_spec(SHIPPED).spec)


def line_of(text: str, fragment: str) -> int:
    """1-based line of the only line containing ``fragment``."""
    hits = [i + 1 for i, ln in enumerate(text.splitlines()) if fragment in ln]
    assert len(hits) == 1, (fragment, hits)
    return hits[0]


# --------------------------------------------------------------------------- the shipped file
def test_the_shipped_graph_validates_and_is_summarised() -> None:
    assert shipped_names("mdp") == ["mdp-gripper"]
    assert resolve("mdp-gripper", "mdp") == SHIPPED
    result = run("validate", SHIPPED)
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    out = result.stdout
    assert f"{SHIPPED}: mdp ok" in out and "1 of 1 file(s) valid" in out
    assert "arcs: 20" in out and "alpha: 0.85; beta: 0.12; rest: 0.03" in out
    assert "warning" not in out
    # every action node on its own line, with the arcs' probabilities and rewards
    assert "  OK --release-->: OK (p alpha = 0.85, r ok: 20(F_max-F)/F_max(1+t), F_max 2500 mN)" in out
    data = json.loads(run("validate", "--json", SHIPPED).stdout)[0]
    assert data["kind"] == "mdp" and data["arcs"] == 20 and data["never_expected_reward"] == -16.0
    assert data["parameters"] == {"alpha": 0.85, "beta": 0.12, "rest": 0.03}
    assert data["states"]["crushing"] == "operator's flag"


def test_the_shipped_graph_has_the_chapters_constants_and_shape() -> None:
    spec = load_spec(SHIPPED).spec
    assert (spec.parameters.alpha, spec.parameters.beta) == (0.85, 0.12)
    assert (spec.ok_reward.c, spec.ok_reward.f_max_mn, spec.never_expected_reward) == (20, 2500, -16)
    assert spec.solve.gamma == 0.47
    mdp = mdp_from_spec(spec)
    assert mdp.available.all()  # both actions in every state
    assert mdp.arc.sum(axis=2).max() == 3  # "the maximum outdegree of an action node is 3"
    np.testing.assert_allclose(mdp.P.sum(axis=2), 1.0, atol=1e-12)
    # rewards on transitions into OK, punishments on transitions into the undesirable states
    R = mdp.reward_matrix(time_in_state_s=2.0, force_mn=1000.0)
    into_ok = mdp.arc[:, :, OK]
    assert (R[:, :, OK][into_ok] > 0).all()
    for bad in (NOT_TOUCHING, SLIPPING, CRUSHING):
        assert (R[:, :, bad][mdp.arc[:, :, bad]] < 0).all()
    # the chapter's OK reward for both actions
    assert mdp.form[OK, GRIP, OK] == mdp.form[OK, RELEASE, OK] == OK_FORM
    assert R[OK, GRIP, OK] == R[OK, RELEASE, OK] == pytest.approx(20 * (2500 - 1000) / 2500 * (1 + 2.0))


# --------------------------------------------------------------------------- refused variants
Variant = tuple[str, Callable[[str], str], str, str, str]

VARIANTS: list[Variant] = [
    (
        "probabilities-not-summing-to-1",
        lambda t: t.replace(
            "to: slipping, probability: beta, reward: -2,", "to: slipping, probability: 0.1, reward: -2,"
        ),
        "{from: not_touching, action: grip, to: OK",
        "arcs[0].probability",
        "probabilities of not_touching --grip--> sum to 0.98, not 1",
    ),
    (
        "unknown-state",
        lambda t: t.replace(
            "{from: crushing, action: grip, to: crushing", "{from: crushing, action: grip, to: crushed"
        ),
        "{from: crushing, action: grip, to: crushed",
        "arcs[10].to",
        "unknown state 'crushed' (states: not_touching, slipping, crushing, OK)",
    ),
    (
        "unknown-action",
        lambda t: t.replace(
            "{from: crushing, action: grip, to: crushing", "{from: crushing, action: squeeze, to: crushing"
        ),
        "action: squeeze",
        "arcs[10].action",
        "unknown action 'squeeze' (actions: grip, release)",
    ),
    (
        "unreachable-state",
        lambda t: t.replace(
            '  - {from: OK, action: grip, to: crushing, probability: beta, reward: -8, note: "squeezed too hard"}\n', ""
        ).replace(
            "{from: OK, action: grip, to: slipping, probability: rest,",
            "{from: OK, action: grip, to: slipping, probability: 0.15,",
        ),
        "arcs:",
        "arcs",
        "state(s) crushing cannot be reached from the start state 'not_touching'",
    ),
    (
        "non-finite-reward",
        lambda t: t.replace("reward: -8, note", "reward: .inf, note"),
        "reward: .inf",
        "arcs[15].reward",
        "reward must be finite (got inf)",
    ),
    (
        "non-finite-timed-reward",
        lambda t: t.replace(
            'reward: {timed: -4},\n     note: "still crushing"', 'reward: {timed: .nan},\n     note: "still crushing"'
        ),
        "reward: {timed: .nan}",
        "arcs[12].reward.timed",
        "reward must be finite (got nan)",
    ),
    (
        "alpha-plus-beta-at-least-1",
        lambda t: t.replace("beta: 0.12}", "beta: 0.2}"),
        "parameters: {alpha",
        "parameters",
        "alpha + beta = 1.05 must be < 1",
    ),
    (
        "probability-above-1",
        lambda t: t.replace(
            "to: not_touching, probability: 1, reward: never,", "to: not_touching, probability: 1.5, reward: never,"
        ),
        "probability: 1.5",
        "arcs[3].probability",
        "probability 1.5 is outside [0, 1]",
    ),
    (
        "unknown-parameter-name",
        lambda t: t.replace("to: OK, probability: alpha, reward: 10,", "to: OK, probability: gamma, reward: 10,"),
        "probability: gamma",
        "arcs[0].probability",
        "Input should be 'alpha', 'beta' or 'rest'",
    ),
    (
        "unknown-state-key",
        lambda t: t.replace("  OK:\n    description", "  holding:\n    description"),
        "  holding:",
        "states.holding",
        "unknown key 'holding'",
    ),
    (
        "duplicate-arc",
        lambda t: t.replace(
            '  - {from: OK, action: grip, to: crushing, probability: beta, reward: -8, note: "squeezed too hard"}\n',
            '  - {from: OK, action: grip, to: crushing, probability: beta, reward: -8, note: "squeezed too hard"}\n'
            "  - {from: OK, action: grip, to: crushing, probability: 0, reward: -9}\n",
        ),
        "probability: 0, reward: -9",
        "arcs[16]",
        "duplicate arc OK --grip--> crushing (also arcs[15])",
    ),
    (
        "crushing-by-force-without-threshold",
        lambda t: t.replace("    by: operator\n", "    by: force\n"),
        "  crushing:",
        "states.crushing.force_above_mn",
        "by: force needs force_above_mn (mN)",
    ),
]


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_a_malformed_graph_is_refused_with_file_line_and_exit_2(variant: Variant, tmp_path: Path) -> None:
    name, change, fragment, loc, message = variant
    text = change(TEXT)
    assert text != TEXT, name
    path = tmp_path / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    line = line_of(text, fragment)
    for args in (("validate", path), ("mdp", "solve", path)):
        result = run(*args)
        assert_user_error(result, f"{path}:{line}: {loc}: ", message)


def test_a_misspelt_name_is_reported_once_not_as_a_cascade(tmp_path: Path) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text(
        TEXT.replace("{from: not_touching, action: grip, to: OK,", "{from: not_touching, action: grip, to: ok,")
    )
    result = run("validate", path)
    assert_user_error(result, "arcs[0].to: unknown state 'ok'")
    assert result.stderr.count("\n") == 1, result.stderr  # no 'sum to 0.15' or 'unreachable' echo of the typo


def test_a_missing_action_node_is_a_warning_and_every_problem_is_reported_at_once(tmp_path: Path) -> None:
    path = tmp_path / "no-release.yaml"
    text = TEXT.replace(
        "  - {from: not_touching, action: release, to: not_touching, probability: 1, reward: never,\n"
        '     note: "not closing with nothing held: never in a trained network (Table 5.1: force Z gives VVL)"}\n',
        "",
    )
    assert text != TEXT
    path.write_text(text)
    result = run("validate", path)
    assert result.exit_code == 0, result.stderr
    assert "state 'not_touching' has no arcs for 'release'" in result.stdout
    both = text.replace("beta: 0.12}", "beta: 0.2}").replace("reward: -8, note", "reward: .inf, note")
    path.write_text(both)
    result = run("validate", path)
    assert_user_error(result, "parameters: alpha + beta", "arcs[14].reward: reward must be finite")


# --------------------------------------------------------------------------- value iteration
def two_state(p_stay: float = 0.8) -> MDP:
    """States a, b; actions stay, move. a-stay: r 1, stays w.p. p_stay else b (r 1); a-move: b, r 0;
    b-stay: b, r 3; b-move: a, r 0 (all fixed)."""
    P = np.zeros((2, 2, 2))
    P[0, 0] = [p_stay, 1 - p_stay]
    P[0, 1] = [0, 1]
    P[1, 0] = [0, 1]
    P[1, 1] = [1, 0]
    value = np.zeros((2, 2, 2))
    value[0, 0] = [1, 1]
    value[1, 0, 1] = 3
    return MDP(
        P=P,
        arc=P > 0,
        form=np.full((2, 2, 2), FIXED, dtype=np.int8),
        value=value,
        start=0,
        states=("a", "b"),
        actions=("stay", "move"),
    )


def test_value_iteration_matches_a_hand_solved_two_state_mdp() -> None:
    # gamma 0.1: V(b) = 3 / (1 - 0.1) = 10/3; in a: move gives 0 + 0.1 * 10/3 = 1/3,
    # stay gives V = 1 + 0.1 (0.8 V + 0.2 * 10/3) -> V = (1 + 1/15) / 0.92 = 1.1594: stay is best.
    res = value_iteration(two_state(), 0.1)
    assert res.converged
    np.testing.assert_allclose(res.values, [(1 + 1 / 15) / 0.92, 10 / 3], atol=1e-9)
    assert list(res.best_action) == [0, 0]
    np.testing.assert_allclose(res.expected_reward, [[1.0, 0.0], [3.0, 0.0]])
    # gamma 0.5: V(b) = 6; move: 3; stay: V = 1 + 0.5 (0.8 V + 1.2) -> V = 1.6 / 0.6 = 2.667: move
    res = value_iteration(two_state(), 0.5)
    np.testing.assert_allclose(res.values, [3.0, 6.0], atol=1e-9)
    assert list(res.best_action) == [1, 0]
    # gamma 0.9: V(b) = 30; move: 27; stay: V = (1 + 0.9 * 0.2 * 30) / (1 - 0.72) = 6.4 / 0.28 = 22.86: move
    res = value_iteration(two_state(), 0.9)
    np.testing.assert_allclose(res.values, [27.0, 30.0], atol=1e-8)
    assert list(res.best_action) == [1, 0]
    # gamma 0: only the immediate expected reward counts, one sweep (and one to see nothing changed)
    res = value_iteration(two_state(), 0.0)
    np.testing.assert_allclose(res.values, [1.0, 3.0])
    assert res.iterations == 2


def naive_value_iteration(mdp: MDP, gamma: float, t: float, f: float, sweeps: int) -> list[float]:
    S, A = len(mdp.states), len(mdp.actions)
    V = [0.0] * S
    for _ in range(sweeps):
        new = []
        for s in range(S):
            best = -float("inf")
            for a in range(A):
                if not mdp.arc[s, a].any():
                    continue
                q = 0.0
                for d in range(S):
                    if not mdp.arc[s, a, d]:
                        continue
                    v, form = float(mdp.value[s, a, d]), int(mdp.form[s, a, d])
                    r = (
                        v
                        if form == FIXED
                        else v * (1 + t)
                        if form == TIMED
                        else v * (mdp.f_max_mn - f) / mdp.f_max_mn * (1 + t)
                    )
                    q += float(mdp.P[s, a, d]) * (r + gamma * V[d])
                best = max(best, q)
            new.append(best)
        V = new
    return V


@pytest.mark.parametrize("gamma", [0.0, 0.47, 0.9])
@pytest.mark.parametrize(("t", "f"), [(0.0, 1000.0), (1.5, 2200.0)])
def test_value_iteration_agrees_with_a_naive_loop(gamma: float, t: float, f: float) -> None:
    mdp = shipped_mdp()
    res = value_iteration(mdp, gamma, time_in_state_s=t, force_mn=f)
    naive = naive_value_iteration(mdp, gamma, t, f, res.iterations)
    np.testing.assert_allclose(res.values, naive, rtol=1e-12, atol=1e-9)
    # and the result is the fixed point of the Bellman optimality operator
    q = res.expected_reward + gamma * (mdp.P @ res.values)
    np.testing.assert_allclose(q.max(axis=1), res.values, atol=1e-8)
    assert (res.best_action == q.argmax(axis=1)).all()


def test_value_iteration_on_random_mdps_matches_a_naive_loop() -> None:
    rng = np.random.default_rng(7)
    for _ in range(5):
        P = rng.random((4, 2, 4)) * (rng.random((4, 2, 4)) < 0.7)
        P[:, :, 0] += 1e-3  # every node has an arc
        P /= P.sum(axis=2, keepdims=True)
        form = rng.integers(0, 3, size=(4, 2, 4)).astype(np.int8)
        mdp = MDP(P=P, arc=P > 0, form=form, value=rng.normal(0, 10, size=(4, 2, 4)))
        res = value_iteration(mdp, 0.8, time_in_state_s=0.7, force_mn=900.0)
        naive = naive_value_iteration(mdp, 0.8, 0.7, 900.0, res.iterations)
        np.testing.assert_allclose(res.values, naive, rtol=1e-12, atol=1e-9)


def test_value_iteration_refuses_a_discount_of_one() -> None:
    with pytest.raises(InputError, match="gamma"):
        value_iteration(two_state(), 1.0)


# --------------------------------------------------------------------------- nfgrip mdp solve
def test_mdp_solve_prints_values_best_actions_and_expected_rewards() -> None:
    result = run("mdp", "solve", "mdp-gripper")
    assert result.exit_code == 0, result.stderr
    out = result.stdout
    assert "gamma 0.47" in out and "converged" in out
    assert "E[r | grip]" in out and "E[r | release]" in out  # brackets escaped, not eaten as markup
    res = value_iteration(shipped_mdp(), 0.47)
    for name, v, a in zip(("not_touching", "slipping", "crushing", "OK"), res.values, res.best_action, strict=True):
        row = next(ln for ln in out.splitlines() if ln.startswith(("│", "|")) and f" {name} " in ln)
        assert f"{v:.4f}" in row and ("grip" if a == GRIP else "release") in row


def test_mdp_solve_json_and_gamma() -> None:
    a = json.loads(run("mdp", "solve", SHIPPED, "--json").stdout)
    b = json.loads(run("mdp", "solve", SHIPPED, "--json", "--gamma", "0.9").stdout)
    assert a["gamma"] == 0.47 and b["gamma"] == 0.9 and a["converged"] and b["converged"]
    assert [s["state"] for s in a["states"]] == ["not_touching", "slipping", "crushing", "OK"]
    res = value_iteration(shipped_mdp(), 0.9)
    np.testing.assert_allclose([s["value"] for s in b["states"]], res.values, rtol=1e-12)
    for s in b["states"]:
        assert s["value"] > next(x for x in a["states"] if x["state"] == s["state"])["value"]
        assert set(s["expected_reward"]) == {"grip", "release"}
    t = json.loads(run("mdp", "solve", SHIPPED, "--json", "--time-in-state", "2", "--force", "500").stdout)
    ok = next(s for s in t["states"] if s["state"] == "OK")
    assert (t["time_in_state_s"], t["force_mn"]) == (2.0, 500.0)
    # OK --release--> : alpha * 20 (2500 - 500)/2500 (1 + 2) + beta * -1 (1 + 2) + rest * -16
    assert ok["expected_reward"]["release"] == pytest.approx(0.85 * 20 * 0.8 * 3 - 0.12 * 3 - 0.03 * 16)


def test_mdp_solve_refuses_bad_options_and_files(tmp_path: Path) -> None:
    assert_user_error(run("mdp", "solve", SHIPPED, "--gamma", "1"), "--gamma 1.0", "[0, 0.999]")
    assert_user_error(run("mdp", "solve", SHIPPED, "--gamma", "-0.1"), "--gamma")
    assert_user_error(run("mdp", "solve", SHIPPED, "--time-in-state", "-1"), "--time-in-state")
    assert_user_error(run("mdp", "solve", "no-such-graph"), "no such file", "mdp-gripper")
    assert_user_error(run("mdp", "solve", REPO / "rulebases" / "table-5.2.yaml"), "expected a mdp file")


@pytest.mark.parametrize("as_json", [False, True])
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--time-in-state", "1e308"], "--time-in-state 1e+308: give a time in [0, 600] s"),
        (["--time-in-state", "nan"], "--time-in-state nan"),
        (["--force", "1e308"], "--force 1e+308: give a force in [0, 1e+06] mN"),
        (["--gamma", "0.9999"], "--gamma 0.9999: give a discount in [0, 0.999]"),
    ],
)
def test_mdp_solve_refuses_options_that_overflow(args: list[str], message: str, as_json: bool) -> None:
    result = run("mdp", "solve", SHIPPED, *args, *(["--json"] if as_json else []))
    assert_user_error(result, message)
    assert result.stdout == "" and "nan" not in result.stdout


HUGE: list[tuple[str, str, str, str]] = [
    ("reward: -8, note", "reward: 1e308, note", "arcs[15].reward", "reward 1e+308 is outside [-1e+06, 1e+06]"),
    ("reward: {timed: -4}", "reward: {timed: -2e6}", "arcs[8].reward.timed", "reward -2e+06 is outside"),
    ("ok_reward: {c: 20,", "ok_reward: {c: 1e308,", "ok_reward.c", "less than or equal to 1000000"),
    ("f_max_mn: 2500}", "f_max_mn: 1e-300}", "ok_reward.f_max_mn", "greater than or equal to 1"),
    ("never_expected_reward: -16", "never_expected_reward: -1e308", "never_expected_reward", "greater than or"),
    ("time_in_state_s: 0.0 ", "time_in_state_s: 1e308 ", "solve.time_in_state_s", "less than or equal to 600"),
    ("gamma: 0.47 ", "gamma: 0.9999 ", "solve.gamma", "less than or equal to 0.999"),
    ("force_mn: 1000 ", "force_mn: 1e308 ", "solve.force_mn", "less than or equal to 1000000"),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "loc", "message"), HUGE, ids=[h[2] for h in HUGE])
def test_rewards_and_settings_too_large_for_finite_values_are_refused_at_their_line(
    old: str, new: str, loc: str, message: str, tmp_path: Path
) -> None:
    text = TEXT.replace(old, new, 1)
    assert text != TEXT
    path = tmp_path / "huge.yaml"
    path.write_text(text, encoding="utf-8")
    line = line_of(text, new)
    for args in (("mdp", "solve", path), ("mdp", "solve", path, "--json")):
        result = run(*args)
        assert_user_error(result, f"{path}:{line}: {loc}: ", message)
        assert result.stdout == ""


NOT_NUMBERS: list[tuple[str, str, str]] = [
    ("to: OK, probability: alpha, reward: 10,", "to: OK, probability: true, reward: 10,", "arcs[0].probability"),
    ("to: OK, probability: alpha, reward: 10,", "to: OK, probability: '0.85', reward: 10,", "arcs[0].probability"),
    ("to: OK, probability: alpha, reward: 10,", "to: OK, probability: alpha, reward: '10',", "arcs[0].reward"),
    ("reward: {timed: -4}", "reward: {timed: true}", "arcs[8].reward"),
    ("parameters: {alpha: 0.85", "parameters: {alpha: '0.85'", "parameters.alpha"),
    ("ok_reward: {c: 20,", "ok_reward: {c: yes,", "ok_reward.c"),
    ("never_expected_reward: -16", "never_expected_reward: '-16'", "never_expected_reward"),
    ("force_at_most_mn: 0 ", "force_at_most_mn: false ", "states.not_touching.force_at_most_mn"),
    ("gamma: 0.47 ", "gamma: '0.47' ", "solve.gamma"),
]


@pytest.mark.parametrize(("old", "new", "loc"), NOT_NUMBERS)
def test_numbers_in_an_mdp_file_are_strict(old: str, new: str, loc: str, tmp_path: Path) -> None:
    text = TEXT.replace(old, new, 1)
    assert text != TEXT
    path = tmp_path / "strings.yaml"
    path.write_text(text, encoding="utf-8")
    line = line_of(text, new)
    assert_user_error(run("validate", path), f"{path}:{line}: {loc}", "valid number")


def test_value_iteration_refuses_nan_inputs_and_values_that_overflow() -> None:
    mdp = shipped_mdp()
    for kw in ({"time_in_state_s": float("nan")}, {"time_in_state_s": -1.0}, {"force_mn": float("inf")}):
        with pytest.raises(InputError, match="must be a finite"):
            value_iteration(mdp, 0.47, **kw)
    with pytest.raises(InputError, match="gamma nan"):
        value_iteration(mdp, float("nan"))
    with pytest.raises(InputError, match="expected reward of .* is not finite"):
        value_iteration(mdp, 0.47, time_in_state_s=1e308)
    big = dataclasses.replace(two_state(), value=np.full((2, 2, 2), 1e308))  # finite rewards, infinite values
    with pytest.raises(InputError, match="values are not finite"):
        value_iteration(big, 0.9)


def test_schema_mdp() -> None:
    result = run("schema", "mdp")
    assert result.exit_code == 0, result.stderr
    schema = json.loads(result.stdout)
    assert {"kind", "states", "actions", "parameters", "arcs", "ok_reward", "solve"} <= set(schema["properties"])
    assert set(schema["$defs"]["Arc"]["properties"]) == {"from", "action", "to", "probability", "reward", "note"}
    assert "mdp" in run("schema").stdout


# --------------------------------------------------------------------------- classification
def test_classification_is_vectorised_and_matches_a_naive_loop() -> None:
    rng = np.random.default_rng(3)
    force = rng.choice([0.0, 2.0, 500.0, 2400.0, 2500.0], size=200)
    slip = rng.choice([0.0, 0.5, 3.0], size=200)
    crushed = rng.random(200) < 0.2
    volts = rng.choice([-5.0, -0.5, 0.0, 0.5, 5.0], size=200)
    for cls in (Classifier(), Classifier(slipping_above_mm_s=1.0, crushing_by="force", crushing_above_mn=2400.0)):
        got = cls.state(force, slip, crushed)
        for f, s, c, g in zip(force, slip, crushed, got, strict=True):
            crush = c if cls.crushing_by == "operator" else f > cls.crushing_above_mn
            want = NOT_TOUCHING if f <= 0 else CRUSHING if crush else SLIPPING if s > cls.slipping_above_mm_s else OK
            assert g == want
        assert list(cls.action(volts)) == [GRIP if v > 0 else RELEASE for v in volts]


# --------------------------------------------------------------------------- the reward in closed loop
STANDARD = setup_from_scenario(load_spec(REPO / "scenarios" / "standard.yaml").spec)
SUPERVISED = NetworkController(
    network_from_spec(load_spec(REPO / "rulebases" / "table-5.1-supervised.yaml").spec), "table-5.1-supervised"
)


def closed_loop(setup, controller, mdp: MDP, scalar: bool | None = None):  # type: ignore[no-untyped-def]
    """Run one trial with the MDP reward; per step: reward, readings after, voltage, reward object's state."""
    first = setup[0] if isinstance(setup, list) else setup
    reward = MdpReward(mdp, first.control_period_s)
    sim = Sim(setup, reward=reward, scalar=scalar)
    res = sim.reset()
    log: dict[str, list] = {k: [] for k in ("r", "force", "slip", "v", "state", "t", "crushed", "failed")}  # type: ignore[type-arg]
    while not res.truncated:
        res = sim.step(controller(res.signals))
        log["r"].append(res.reward.copy())
        log["force"].append(res.readings["force"].copy())
        log["slip"].append(res.readings["slip"].copy())
        log["v"].append(sim.voltage.copy())
        log["state"].append(reward.state.copy())
        log["t"].append(reward.time_in_state_s.copy())
        log["crushed"].append(res.state.crushed.copy())
        log["failed"].append(reward.failed.copy())
    return reward, {k: np.array(v).T for k, v in log.items()}  # (B, T)


def recount(mdp: MDP, log, period: float):  # type: ignore[no-untyped-def]
    """The rewards and transition counts recomputed from the logged readings, one element, in plain Python."""
    cls, rewards, counts, unexpected = mdp.classifier, [], {}, 0
    s, t, touched, failed = mdp.start, 0.0, False, False
    for k in range(log["r"].shape[1]):
        f, sl, v, c = (float(log[n][0, k]) for n in ("force", "slip", "v", "crushed"))
        d = (
            NOT_TOUCHING
            if f <= cls.not_touching_max_mn
            else CRUSHING
            if c
            else SLIPPING
            if sl > cls.slipping_above_mm_s
            else OK
        )
        a = GRIP if v > cls.grip_above_v else RELEASE
        if failed:
            rewards.append(0.0)
        elif not mdp.arc[s, a, d]:
            rewards.append(mdp.never_expected)
            unexpected += 1
        else:
            val, form = float(mdp.value[s, a, d]), int(mdp.form[s, a, d])
            rewards.append(
                val if form == FIXED else val * (1 + t) if form == TIMED else val * (2500 - f) / 2500 * (1 + t)
            )
        if not failed:
            counts[(s, a, d)] = counts.get((s, a, d), 0) + 1
        failed = failed or (touched and d == NOT_TOUCHING) or d == CRUSHING
        touched = touched or f > cls.not_touching_max_mn
        t = t + period if d == s else 0.0
        s = d
    return np.array(rewards), counts, unexpected


def test_the_mdp_reward_on_a_closed_loop_rollout_of_table_5_1_on_standard() -> None:
    mdp = shipped_mdp()
    reward, log = closed_loop(STANDARD, SUPERVISED, mdp)
    r = log["r"][0]
    assert np.isfinite(r).all() and r.shape == (STANDARD.n_control_steps,)
    assert not reward.failed[0] and reward.unexpected[0] == 0  # the chapter's controller holds: every arc expected
    want, counts, unexpected = recount(mdp, log, STANDARD.control_period_s)
    np.testing.assert_allclose(r, want, rtol=1e-12, atol=1e-12)
    assert unexpected == 0
    observed = {tuple(int(i) for i in idx): int(reward.counts[0][tuple(idx)]) for idx in np.argwhere(reward.counts[0])}
    assert observed == counts
    # the pulses at 3 and 5 s and the accelerations make it slip, and it recovers
    assert counts[(OK, GRIP, SLIPPING)] + counts.get((OK, RELEASE, SLIPPING), 0) >= 2
    assert counts[(SLIPPING, GRIP, OK)] >= 2
    # the OK reward grows with the time in OK: along a stay in OK, r / (c (F_max - F)/F_max) = 1 + t_OK
    state = log["state"][0]
    prev = np.concatenate([[mdp.start], state[:-1]])
    stay = (prev == OK) & (state == OK)
    scale = 20 * (2500 - log["force"][0]) / 2500
    t_ok = r[stay] / scale[stay] - 1
    assert t_ok.max() > 1.0  # held for more than a second
    runs = np.split(np.arange(r.size)[stay], np.nonzero(np.diff(np.arange(r.size)[stay]) != 1)[0] + 1)
    longest = max(runs, key=len)
    steps = np.diff(t_ok[np.isin(np.arange(r.size)[stay], longest)])
    np.testing.assert_allclose(steps, STANDARD.control_period_s, rtol=1e-9)  # one period more each step
    assert (np.diff(r[longest] / scale[longest]) > 0).all()


def test_a_drop_gives_the_drop_punishment_and_ends_the_rewards() -> None:
    mdp = shipped_mdp()

    class LetGoAt4s:
        """The chapter's supervised controller, then -5 V (opening) from 4 s on."""

        def __init__(self) -> None:
            self.k = 0

        def __call__(self, signals):  # type: ignore[no-untyped-def]
            t = self.k * STANDARD.control_period_s
            self.k += 1
            return np.full(1, -5.0) if t >= 4.0 else SUPERVISED(signals)

    reward, log = closed_loop(STANDARD, LetGoAt4s(), mdp)
    assert reward.failed[0]
    k = int(np.argmax(log["failed"][0]))  # the step of the drop
    assert log["state"][0, k] == NOT_TOUCHING and log["r"][0, k] == -16.0  # released a held object: 'never'
    assert (log["r"][0, k + 1 :] == 0.0).all()
    assert k * STANDARD.control_period_s >= 4.0 - 1e-9
    # the sensor failure: the chapter's supervised controller drops the object although it grips
    fail = setup_from_scenario(load_spec(REPO / "scenarios" / "sensor-failure.yaml").spec)
    reward, log = closed_loop(fail, SUPERVISED, mdp)
    k = int(np.argmax(log["failed"][0]))
    assert reward.failed[0] and log["r"][0, k] == -10.0  # slipping --grip--> not_touching: dropped despite gripping
    assert np.isfinite(log["r"]).all()


def test_an_observed_transition_without_an_arc_gets_the_never_expected_reward_and_is_counted() -> None:
    base = shipped_mdp()
    # the same graph without 'slipping --grip--> slipping' (its probability moved to the recovery)
    P, arc = base.P.copy(), base.arc.copy()
    P[SLIPPING, GRIP, OK] += P[SLIPPING, GRIP, SLIPPING]
    P[SLIPPING, GRIP, SLIPPING] = 0.0
    arc[SLIPPING, GRIP, SLIPPING] = False
    cut = dataclasses.replace(base, P=P, arc=arc, never_expected=-16.0)
    full_reward, full = closed_loop(STANDARD, SUPERVISED, base)
    cut_reward, log = closed_loop(STANDARD, SUPERVISED, cut)
    n = int(full_reward.counts[0, SLIPPING, GRIP, SLIPPING])
    assert n > 0
    assert cut_reward.unexpected[0] == n and full_reward.unexpected[0] == 0
    changed = full["r"][0] != log["r"][0]
    assert changed.sum() == n and (log["r"][0][changed] == -16.0).all()
    want, _, unexpected = recount(cut, log, STANDARD.control_period_s)
    assert unexpected == n
    np.testing.assert_allclose(log["r"][0], want, rtol=1e-12, atol=1e-12)


def test_the_mdp_reward_is_deterministic_and_the_same_on_both_backends_and_in_a_batch() -> None:
    mdp = shipped_mdp()
    a = closed_loop(STANDARD, SUPERVISED, mdp, scalar=True)[1]
    b = closed_loop(STANDARD, SUPERVISED, mdp, scalar=True)[1]
    c = closed_loop(STANDARD, SUPERVISED, mdp, scalar=False)[1]
    fail = setup_from_scenario(load_spec(REPO / "scenarios" / "standard-fault.yaml").spec)
    reward, both = closed_loop([STANDARD, fail], SUPERVISED, mdp)
    single_fail = closed_loop(fail, SUPERVISED, mdp)[1]
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_allclose(a[k], c[k], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(both[k][0], c[k][0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(both[k][1], single_fail[k][0], rtol=1e-9, atol=1e-9)
    assert list(reward.failed) == [False, True]


def test_the_numeric_mdp_imports_no_spec_or_ui_libraries() -> None:
    code = (
        "import sys, nfgrip_cli.learn.mdp; "
        "bad = [m for m in ('pydantic', 'yaml', 'rich', 'typer') if m in sys.modules]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_reward_forms_by_hand() -> None:
    mdp = shipped_mdp()
    s = [NOT_TOUCHING, SLIPPING, OK, OK, CRUSHING]
    a = [GRIP, GRIP, RELEASE, GRIP, GRIP]
    d = [OK, SLIPPING, OK, NOT_TOUCHING, CRUSHING]
    r, has = mdp.reward(s, a, d, [2.0, 2.0, 2.0, 2.0, 2.0], [1000.0] * 5)
    # fixed 10; timed -2 (1 + 2); ok 20 * 0.6 * 3; no arc OK --grip--> not_touching: -16; 'never' arc: -16
    np.testing.assert_allclose(r, [10.0, -6.0, 36.0, -16.0, -16.0])
    assert list(has) == [True, True, True, False, True]
    for combo in itertools.product(range(4), range(2), range(4)):
        rr, hh = mdp.reward(*([x] for x in combo), [0.0], [0.0])
        assert np.isfinite(rr).all() and hh[0] == mdp.arc[combo]
