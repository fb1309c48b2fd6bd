"""``nfgrip mdp solve``: value iteration on a hand-designed MDP transition graph (kind: mdp)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any

import typer

from ..errors import InputError
from ..resources import resolve
from .common import emit_json, guarded, load_spec, out
from .root import app

if TYPE_CHECKING:
    from ..specs import Loaded

mdp_app = typer.Typer(help="The MDP transition graph (kind: mdp): check a hand-designed graph.", no_args_is_help=True)
app.add_typer(mdp_app, name="mdp")


@mdp_app.command("solve")
@guarded
def mdp_solve(
    file: Annotated[str, typer.Argument(help="A kind: mdp file, or the name of a shipped one (mdp-gripper).")],
    gamma: Annotated[
        float | None,
        typer.Option(help="Discount factor in [0, 0.999] (default: the file's solve.gamma; chapter 0.47)."),
    ] = None,
    time_in_state: Annotated[
        float | None,
        typer.Option("--time-in-state", help="Nominal time in the origin state for time-scaled rewards, s (0 to 600)."),
    ] = None,
    force_mn: Annotated[
        float | None, typer.Option("--force", help="Nominal measured force for the OK reward, mN (0 to 1e6).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Value iteration on the graph: each state's value, best action and expected one-step reward per action."""
    from ..build import mdp_from_spec
    from ..learn.mdp import value_iteration
    from ..specs.mdp import MAX_FORCE_MN, MAX_GAMMA, MAX_TIME_IN_STATE_S

    if gamma is not None and not (math.isfinite(gamma) and 0.0 <= gamma <= MAX_GAMMA):
        raise InputError(
            f"--gamma {gamma}: give a discount in [0, {MAX_GAMMA:g}] (the graph is continuing: 1 diverges, "
            f"and above {MAX_GAMMA:g} value iteration does not converge in its iterations)"
        )
    if time_in_state is not None and not (math.isfinite(time_in_state) and 0 <= time_in_state <= MAX_TIME_IN_STATE_S):
        raise InputError(
            f"--time-in-state {time_in_state}: give a time in [0, {MAX_TIME_IN_STATE_S:g}] s (no trial is longer)"
        )
    if force_mn is not None and not (math.isfinite(force_mn) and 0 <= force_mn <= MAX_FORCE_MN):
        raise InputError(f"--force {force_mn}: give a force in [0, {MAX_FORCE_MN:g}] mN")
    loaded = load_spec(resolve(file, "mdp"), expect="mdp")
    spec = loaded.spec
    g = spec.solve.gamma if gamma is None else gamma
    t = spec.solve.time_in_state_s if time_in_state is None else time_in_state
    f = spec.solve.force_mn if force_mn is None else force_mn
    mdp = mdp_from_spec(spec)
    res = value_iteration(mdp, g, time_in_state_s=t, force_mn=f)
    rows = _state_rows(mdp, res)
    if as_json:
        emit_json(
            {
                "file": str(loaded.path),
                "name": spec.name,
                "gamma": g,
                "time_in_state_s": t,
                "force_mn": f,
                "iterations": res.iterations,
                "converged": res.converged,
                "states": rows,
                "warnings": loaded.render_warnings(),
            }
        )
        return
    _print(loaded, res, rows, mdp.actions, (g, t, f))


def _state_rows(mdp: Any, res: Any) -> list[dict[str, Any]]:
    """Per state: its value, best action, expected one-step reward and Q per action (None: not possible)."""
    rows = []
    for s, name in enumerate(mdp.states):
        er = {
            a: (None if math.isnan(res.expected_reward[s, k]) else float(res.expected_reward[s, k]))
            for k, a in enumerate(mdp.actions)
        }
        q = {a: (None if math.isinf(res.q[s, k]) else float(res.q[s, k])) for k, a in enumerate(mdp.actions)}
        rows.append(
            {
                "state": name,
                "value": float(res.values[s]),
                "best_action": mdp.actions[res.best_action[s]],
                "expected_reward": er,
                "q": q,
            }
        )
    return rows


def _print(loaded: Loaded, res: Any, rows: list[dict[str, Any]], actions: Any, gtf: tuple[float, float, float]) -> None:
    from rich.table import Table

    from ..report.console import safe

    g, t, f = gtf
    spec = loaded.spec
    out().print(
        f"[bold]{safe(spec.name)}[/bold] ({safe(str(loaded.path))}): value iteration, gamma {g:g}, "
        f"{'converged' if res.converged else 'NOT converged'} in {res.iterations} iteration(s)"
    )
    out().print(f"time-scaled rewards at {t:g} s in the origin state; OK reward at F = {f:g} mN")
    table = Table("state", "value", "best action", *(safe(f"E[r | {a}]") for a in actions))
    for r in rows:
        table.add_row(
            safe(r["state"]),
            f"{r['value']:.4f}",
            safe(r["best_action"]),
            *("-" if v is None else f"{v:.4f}" for v in r["expected_reward"].values()),
        )
    out().print(table)
    for w in loaded.render_warnings():
        out().print(f"[yellow]warning[/yellow]: {safe(w)}")
