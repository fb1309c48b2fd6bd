"""Comparing the learning methods on the sensor-failure protocol (Section 5.5, Figures 5.10–5.12).

Numpy only. Every method starts from the same rule base (Table 5.1 (i), the supervised controller) and
runs the same interactions (:func:`~nfgrip_cli.learn.online.schedule.sensor_failure_schedule`: the force sensor
fails during interaction 1, stays failed after), one learner per seed, all seeds as one batch:

* ``supervised``: the rule base as it is, frozen (it cannot adapt without new data);
* ``reinforcement``: GARIC on-line (:mod:`nfgrip_cli.learn.garic`);
* ``hybrid``: GARIC with the background supervised network of Section 5.4.3
  (:mod:`nfgrip_cli.learn.hybrid`), when given.

Each method is also judged greedy (no exploration, no learning) after its trial on the no-fault
patterns (the healthy controller must not have been broken by learning under the fault).

The chapter's on-line claims (1-3) are decided by the rules of :mod:`nfgrip_cli.repro.claims`, each with
the numbers it read (:func:`claims`); interaction numbers in the report count from 1, so interaction 2 is "the first
interaction after the failure".
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..fuzzy import FuzzyNetwork
from ..fuzzy.membership import FloatArray
from ..learn.confidences import project
from ..learn.garic import Garic, train_garic
from ..learn.online.loop import InteractionLog, new_state, train
from ..learn.online.params import GaricParams
from ..learn.online.schedule import Schedule
from ..seeding import streams
from ..sim.controllers import NetworkController
from ..sim.setup import SimSetup
from .grid import run_grid

Trainer = Callable[..., tuple[tuple[Any, ...], tuple[InteractionLog, ...]]]
"""(start model, schedule, interactions, seeds, recorder) -> (each seed's final model, the interaction logs)"""


TRACED_INTERACTIONS = 10
"""interactions whose traces a trial keeps, from the first (the figures draw the 1st, the 2nd and the 6th)"""


class TraceRecorder:
    """What every learner saw and did in each of the first ``keep`` interactions (:data:`TRACED_INTERACTIONS`):
    time ``t_s`` ``(T,)``; measured slip and force and the applied voltage, ``(B, T)`` each; ``failed``
    ``(B, T)``: 1 where the learner failed (a drop or crush, then a re-grip) after the sample. Later
    interactions are not recorded, so a long trial keeps no more than that.

    A ``recorder`` for :func:`~nfgrip_cli.learn.garic.train_garic` (it passes every step on to another
    recorder, the hybrid's); :meth:`close` ends an interaction (call it from the interaction callback).
    """

    def __init__(
        self,
        period_s: float,
        inner: Callable[..., None] | None = None,
        keep: int = TRACED_INTERACTIONS,
        skip: int = 0,
    ):
        self.period_s = period_s
        self.inner = inner
        self.keep = keep
        self.skip = skip
        """the first ``skip`` interactions (a healthy phase) are not recorded: ``interactions[0]`` is ``skip``"""
        self.interactions: list[dict[str, FloatArray]] = []
        self._rows: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = []
        self._closed = -skip

    def record(self, X: FloatArray, applied: FloatArray, signals: Any, restarted: Any) -> None:
        if 0 <= self._closed < self.keep:
            row = (
                np.array(signals["slip"], dtype=float),
                np.array(signals["force"], dtype=float),
                np.array(applied, dtype=float),
                np.array(restarted, dtype=float),
            )
            self._rows.append(row)
        if self.inner is not None:
            self.inner(X, applied, signals, restarted)

    def close(self) -> None:
        if 0 <= self._closed < self.keep:
            T = len(self._rows)
            cols = [np.stack([r[j] for r in self._rows], axis=1) if T else np.zeros((0, 0)) for j in range(4)]
            self.interactions.append(
                {
                    "t_s": np.arange(T, dtype=float) * self.period_s,
                    "slip_mm_s": cols[0],
                    "force_mn": cols[1],
                    "voltage_v": cols[2],
                    "failed": cols[3],
                }
            )
            self._rows = []
        self._closed += 1


@dataclass(frozen=True, eq=False)
class MethodResult:
    name: str
    held: FloatArray
    """(interactions, seeds): held through the interaction"""
    first_failure_s: FloatArray
    """(interactions, seeds): time of the first failure in the interaction, NaN if none"""
    failures: FloatArray
    """(interactions, seeds): failures (drops/crushes, each followed by a re-grip)"""
    greedy_held: dict[str, FloatArray]
    """per no-fault pattern: (seeds,) held by the final controller, greedy"""
    diverged: FloatArray
    """(seeds,): the learner's critic blew up"""
    held_out: dict[str, FloatArray] | None = None
    """per condition not trained on (other fault gains, masses, pulse times): (seeds,) held, greedy"""
    traces: list[dict[str, FloatArray]] | None = None
    """every learner's measured slip, force, applied voltage and failures in each of the first interactions
    (the figures; :class:`TraceRecorder`, :data:`TRACED_INTERACTIONS`)"""


def supervised_trainer() -> Trainer:
    def run(model: FuzzyNetwork, schedule: Schedule, n: int, seeds: Sequence[int], rec: TraceRecorder) -> Any:
        cb = lambda log, st: rec.close()  # noqa: E731
        res = train_garic(
            model, schedule, n, GaricParams(), seeds, learn=False, recorder=rec.record, callback=cb, log_weights=False
        )
        return res.models, res.logs

    return run


def frozen_trainer(models: Sequence[FuzzyNetwork]) -> Trainer:
    """Learner ``b`` runs ``models[b]`` greedy and frozen through the interactions (as
    :func:`supervised_trainer` runs one controller for every seed): the controllers another run learned."""

    def run(model: FuzzyNetwork, schedule: Schedule, n: int, seeds: Sequence[int], rec: TraceRecorder) -> Any:
        if len(models) != len(seeds):
            raise ValueError(f"{len(models)} controllers for {len(seeds)} seeds")
        learner = Garic(models[0], GaricParams())
        st = new_state(learner, [streams(int(s))["exploration"] for s in seeds])
        for b, m in enumerate(models):
            st.actor.W[0][b] = project(m.weights, st.actor.masks[0])
        cb = lambda log, st: rec.close()  # noqa: E731
        res = train(
            learner, schedule, n, seeds, state=st, learn=False, recorder=rec.record, callback=cb, log_weights=False
        )
        return res.models, res.logs

    return run


def garic_trainer(params: GaricParams, reward: Callable[[int], Any] | None = None) -> Trainer:
    def run(model: FuzzyNetwork, schedule: Schedule, n: int, seeds: Sequence[int], rec: TraceRecorder) -> Any:
        cb = lambda log, st: rec.close()  # noqa: E731
        res = train_garic(
            model, schedule, n, params, seeds, reward=reward, recorder=rec.record, callback=cb, log_weights=False
        )
        return res.models, res.logs

    return run


def compare(
    model: FuzzyNetwork,
    schedule: Schedule,
    interactions: int,
    seeds: Sequence[int],
    methods: Mapping[str, Trainer],
    healthy: Mapping[str, SimSetup],
    held_out: Mapping[str, SimSetup] | None = None,
    on_done: Callable[[str], None] | None = None,
) -> list[MethodResult]:
    """Every method's trial over ``seeds``; its final controllers judged greedy on ``healthy`` (no-fault
    patterns) and on ``held_out`` (conditions not trained on); the first interactions recorded.
    ``on_done(method)`` after each method."""
    out = []
    for name, trainer in methods.items():
        rec = TraceRecorder(schedule(0).substeps * schedule(0).dt_s)
        models, logs = trainer(model, schedule, interactions, seeds, rec)
        pairs = enumerate(zip(models, seeds, strict=True))
        ctrls = {f"{b}": NetworkController(m, f"{name} seed {s}") for b, (m, s) in pairs}
        greedy: dict[str, FloatArray] = {}
        if healthy:
            grid = run_grid(healthy, ctrls, [0])
            greedy = {h: np.array([bool(grid.metrics[(h, c)].held[0]) for c in ctrls]) for h in healthy}
        outside: dict[str, FloatArray] | None = None
        if held_out:
            grid = run_grid(held_out, ctrls, [0])
            outside = {h: np.array([bool(grid.metrics[(h, c)].held[0]) for c in ctrls]) for h in held_out}
        out.append(
            MethodResult(
                name=name,
                held=np.array([log.held for log in logs], dtype=float),
                first_failure_s=np.array([log.failed_at_s for log in logs]),
                failures=np.array([log.failures for log in logs], dtype=float),
                greedy_held=greedy,
                diverged=np.asarray(logs[-1].diverged, dtype=float) if logs else np.zeros(len(seeds)),
                held_out=outside,
                traces=rec.interactions,
            )
        )
        if on_done is not None:
            on_done(name)
    return out


def outcome(r: MethodResult) -> Any:
    """A method's trial as the claim rules read it (:class:`nfgrip_cli.repro.claims.RunOutcome`): the
    greedy no-fault patterns and the held-out fault conditions as judged conditions."""
    from ..repro.claims import Judged, RunOutcome

    def judged(held: FloatArray, faulty: bool) -> Judged:
        h = np.asarray(held, dtype=float)
        nan = np.full(h.shape, np.nan)
        return Judged(h, nan, nan, nan, nan, faulty)

    conds = {k: judged(v, False) for k, v in r.greedy_held.items()}
    conds |= {k: judged(v, True) for k, v in (r.held_out or {}).items()}
    return RunOutcome(r.name, held=r.held, diverged=r.diverged, judged=conds)


def claims(results: Sequence[MethodResult]) -> dict[str, dict[str, Any]]:
    """The chapter's three on-line claims, decided by the rules of :mod:`nfgrip_cli.repro.claims` (the
    same as ``nfgrip reproduce``'s): each with its conditions, the numbers, the verdict and
    ``reproduced`` (the verdict is "reproduced")."""
    from ..repro import claims as rules

    res = {r.name: outcome(r) for r in results}
    out = {c: rules.decide(c, res) for c in ("1", "2", "3") if rules.decidable(c, res)}
    for c in out.values():
        c["reproduced"] = c["verdict"] == "reproduced"
    return out


def hybrid_trainer(
    params: GaricParams,
    hybrid: Any,
    prelabelled: tuple[FloatArray, FloatArray] | list[tuple[FloatArray, FloatArray] | None] | None,
    reward: Callable[[int], Any] | None = None,
) -> Trainer:
    """GARIC with the background SLN (:class:`nfgrip_cli.learn.hybrid.Hybrid`) over every seed."""
    from ..learn.hybrid import Hybrid

    def run(model: FuzzyNetwork, schedule: Schedule, n: int, seeds: Sequence[int], rec: TraceRecorder) -> Any:
        hy = Hybrid(model, hybrid, len(seeds), schedule(0).control_period_s, prelabelled)
        rec.inner = hy.record

        def after(log: InteractionLog, st: Any) -> None:
            hy.after(log, st)
            rec.close()

        res = train_garic(
            model, schedule, n, params, seeds, reward=reward, recorder=rec.record, callback=after, log_weights=False
        )
        return res.models, res.logs

    return run


def result_dict(results: Sequence[MethodResult], claim_rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """JSON-ready, stable keys: ``methods``, ``interactions``, per method and interaction ``held`` (the
    fraction of seeds), ``dropped_at_s`` (first failure times of the seeds that failed), ``greedy_held``,
    and ``claims`` (``reproduced``, ``rule``, ``numbers``)."""
    n = results[0].held.shape[0] if results else 0
    out: dict[str, Any] = {"methods": [r.name for r in results], "interactions": n, "per_method": {}}
    for r in results:
        out["per_method"][r.name] = {
            "held": [float(np.mean(r.held[i])) for i in range(n)],
            "dropped_at_s": [[float(t) for t in r.first_failure_s[i] if not np.isnan(t)] for i in range(n)],
            "failures_mean": [float(np.mean(r.failures[i])) for i in range(n)],
            "greedy_held": {k: float(np.mean(v)) for k, v in r.greedy_held.items()},
            "held_out": {k: float(np.mean(v)) for k, v in (r.held_out or {}).items()},
            "diverged": float(np.mean(r.diverged)),
        }
    out["claims"] = claim_rows
    return _json_safe(out)


def _json_safe(x: Any) -> Any:
    """NaN (a number that could not be measured, e.g. an interaction beyond the trial) becomes None."""
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    if isinstance(x, float) and x != x:
        return None
    return x


FAULT_TRIAL_S = 12.0
"""the judged trials with a failed sensor run at least this long, s: a weakened grip releases slowly (the
printed Table 5.1 (iii) drops the 150 g can at 8.21 s, Table 5.1 (i) the 125 g can at 8.35 s), and a run is
held only if it has settled at its end (:func:`nfgrip_cli.sim.metrics.settled`); the shipped experiments'
fault conditions are as long"""


def held_out_conditions(failed: SimSetup) -> dict[str, SimSetup]:
    """Conditions not trained on, all with the sensor already failed: the trained fault's gain halved-ish
    and raised (x2, x4), other cans (125 g, 210 g) and the manual pushes 1 s later; each runs at least
    :data:`FAULT_TRIAL_S`."""
    import dataclasses

    failed = dataclasses.replace(failed, duration_s=max(failed.duration_s, FAULT_TRIAL_S))

    def gain(g: float) -> SimSetup:
        faults = tuple(dataclasses.replace(f, value=g) if f.kind == "gain" else f for f in failed.faults)
        return dataclasses.replace(failed, faults=faults)

    def mass(m: float) -> SimSetup:
        return dataclasses.replace(failed, obj=dataclasses.replace(failed.obj, mass_kg=m))

    later = tuple(dataclasses.replace(p, start_s=p.start_s + 1.0) for p in failed.pulses)
    return {
        "as trained (fault from the start)": failed,
        "fault gain 2": gain(2.0),
        "fault gain 4": gain(4.0),
        "125 g can": mass(0.125),
        "210 g can": mass(0.21),
        "pushes 1 s later": dataclasses.replace(failed, pulses=later),
    }


COMPARED = ("supervised", "reinforcement", "hybrid")
"""the methods :func:`trainers` assembles"""


def trainers(methods: Sequence[str], config: Any) -> dict[str, Trainer]:
    """The trainers of ``methods`` (each one of :data:`COMPARED`; in that order) for a training config
    (:class:`nfgrip_cli.learn.train.TrainingConfig`) whose source is interactions of a scenario: its GARIC
    and hybrid parameters, its reward, the hybrid's pre-labelled pairs."""
    from ..errors import InputError
    from ..learn.train import OnlineSource, prelabelled_pairs

    src = config.source
    if not isinstance(src, OnlineSource):
        raise InputError("compare runs interactions of a scenario")
    reward = src.reward
    out: dict[str, Trainer] = {}
    if "supervised" in methods:
        out["supervised"] = supervised_trainer()
    if "reinforcement" in methods:
        out["reinforcement"] = garic_trainer(config.garic, reward)
    if "hybrid" in methods:
        out["hybrid"] = hybrid_trainer(config.garic, config.hybrid, prelabelled_pairs(config), reward)
    return out
