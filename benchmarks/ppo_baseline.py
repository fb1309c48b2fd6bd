"""A deep-RL baseline: PPO (Stable-Baselines3) against GARIC on the sensor-failure protocol (issue 12).

    pip install torch==2.13.0            # this machine's CPU build (elsewhere: any CPU torch) -- first
    pip install -e '.[ppo]'              # stable-baselines3 + gymnasium; not part of dev, not run in CI
    python benchmarks/ppo_baseline.py    # from the repo root; prints the table (about 3 min on 2 cores)

Options: ``--seeds N`` (3), ``--minutes M`` (30, the larger budget), ``--jobs J`` (2 processes),
``--reward slip|mdp`` (PPO's reward; slip), ``--skip-large`` (only GARIC's budget), ``--only ppo|garic``,
``--warm-start`` (PPO from Table 5.1 (i), below).

Every choice, said once:

* **The same start?** GARIC starts from Table 5.1 (i) (the supervised rule base, which holds the can until
  the sensor fails); PPO starts from a randomly initialised MLP with no prior. "From the same start" can
  at most mean the same scenario, protocol, reward and simulated budget -- which is what is shared here.
* **Scenario.** ``training/reinforcement-eligibility.yaml`` (GARIC's best constants, README "On-line
  learning"): scenario ``sensor-failure`` cut to 6 s interactions (150 g can, lift-off at 1 s, pushes at
  3 s and 4.5 s, the force sensor reading 3x the true force).
* **PPO's episodes.** The condition after the failure: the fault active from t = 0
  (:func:`nfgrip_cli.learn.online.schedule.with_fault_from_start`, the setup of GARIC's interactions 2, 3, ...),
  through ``GripperEnv(scenario=that_setup)``; each episode is one 6 s interaction gripping anew from open
  fingers, and ends early on a drop or a crush (``terminated``), after which the next episode grips anew
  -- GARIC's re-grip on a failure. Two differences from GARIC's protocol: PPO never sees the healthy
  first interaction (all its experience is with the failed sensor: in its favour), and a held episode is
  not carried over into the next (every episode is a fresh grip with the failed sensor, the condition it
  is judged on; GARIC's held plant continues). A wrapper reproducing the carry-over would need the
  simulator's state injected into the environment, which ``GripperEnv`` does not offer.
* **Observation and action.** The environment's three readings (slip, force, acceleration) divided by
  their ranges (80 mm/s, 2500 mN, 20 m/s^2 -- GARIC's critic normalises the same way); the action in
  [-1, 1] times 5 V (SB3's recommendation for a Gaussian policy; the environment's box is in volts).
  PPO reads the accelerometer too (GARIC's Table 5.1 (i) reads slip and force only): more information,
  not less.
* **Reward.** ``slip`` (default), GARIC's: -(measured slip distance over the period, mm) per step and -10
  on a failure (here the environment's ``terminated``: the true drop or crush; GARIC sees a drop as the
  measured force falling to 0, at nearly the same step). The same reward for both learners. Not the
  MDP file's (``--reward mdp``): its OK reward pays for low *measured* force, which under a 3x gain fault
  means releasing further -- the very cause of the drops.
* **Budgets.** (a) GARIC's: 8 interactions x 6 s = 48 simulated s = 2,824 control steps (8 x 353);
  (b) ``--minutes`` simulated minutes (30: the chapter's Table 5.4/5.5 budget; 300 interactions,
  105,900 steps). PPO's budget counts every control step it simulated, so a dropped episode costs only
  the time up to the drop, as a re-grip costs GARIC only its time inside the 6 s interaction.
* **PPO's constants.** SB3 2.x defaults (``MlpPolicy``: two hidden layers of 64 tanh units for the policy
  and separately for the value; lr 3e-4, gamma 0.99, GAE 0.95, clip 0.2, 10 epochs, minibatch 64, state-
  independent log-std starting at 0, i.e. sigma = 5 V) except ``n_steps = 353``: one update per 6 s of
  simulated experience, so that GARIC's budget allows 8 updates (SB3's default 2,048 would allow one,
  and collect 4,096 steps, more than the budget). CPU, one torch thread per process.
* **Warm start** (``--warm-start``, a variant, not the baseline): the closest PPO can come to GARIC's
  start. Before PPO, the policy's mean is fitted (behaviour cloning: MSE, Adam, 2,000 full-batch steps)
  to Table 5.1 (i)'s voltages on the states it visits gripping the can for 6 s with the sensor healthy
  and with it failed from t = 0 (486 samples: 353 healthy, 133 until the drop; not charged to the
  budget, as GARIC's start was also made off-line), and its sigma is set to GARIC's 0.25 V. The copy is
  judged before PPO runs (printed): like Table 5.1 (i) it should hold without the fault and drop with it.
* **GARIC's run.** One trial of the longest budget's interactions per seed (the seeds as one batch, as
  ``nfgrip compare`` runs them; the slip reward, the eligibility file's constants). A trial is
  deterministic and does not look ahead, so its first 8 interactions are the 8-interaction trial: its
  greedy controllers are judged after 8 interactions (budget (a)), after 20, 50, 100, 150, 200, and at
  the end (budget (b)); the held fraction per 25 interactions is printed too.
* **Seeds.** 0 .. N-1 for both: PPO's ``seed`` (network init, sampling) and the environment's reset seed;
  GARIC's learner seeds (its critic init and exploration). The scenario has no sensor noise.
* **Evaluation** (each final policy, deterministic -- PPO's mean action, GARIC greedy -- seed 0, through
  ``run_grid``, the runs of ``nfgrip simulate``): the failed-sensor trial (a fresh grip with the fault
  from t = 0, 6 s; ``compare``'s "as trained" held-out condition), ``section-5.5`` and ``standard``
  without a fault: held or not; the table reports the fraction of seeds.
* **Recovery.** GARIC: the first interaction after the failure (interaction 2 = 1st after) that is held,
  and how many of the last interactions are held (interaction 8 in (a), the last 10 in (b)). PPO: the
  first training episode (6 s, with the failed sensor) that is held, and the held fraction of its last
  episodes (the stochastic training policy), and per seed the held fraction of the episodes per 150
  simulated s (25 interactions' worth). Both also as simulated seconds with the failed sensor before that
  first hold.
* **Transparency.** GARIC's policy is the rule table (20 rules x <= 8 confidences): the number of cells
  that moved by more than 0.01 and the largest changes (``report.training.rule_changes``). PPO's policy is
  an MLP; its parameter count (policy part, and the value network beside it) is printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from machine import machine_line  # noqa: E402

from nfgrip_cli.build import setup_from_scenario, training_config  # noqa: E402
from nfgrip_cli.experiments.grid import run_grid  # noqa: E402
from nfgrip_cli.learn.online.reward import SlipReward  # noqa: E402
from nfgrip_cli.learn.online.schedule import sensor_failure_schedule, with_fault_from_start  # noqa: E402
from nfgrip_cli.learn.train import OnlineSource  # noqa: E402
from nfgrip_cli.report.training import rule_changes  # noqa: E402
from nfgrip_cli.resources import resolve  # noqa: E402
from nfgrip_cli.sim.controllers import NetworkController  # noqa: E402
from nfgrip_cli.sim.setup import SimSetup  # noqa: E402
from nfgrip_cli.specs import load_spec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "training" / "reinforcement-eligibility.yaml"
HEALTHY = ("section-5.5", "standard")
SCALE = np.array([80.0, 2500.0, 20.0])
"""slip mm/s, force mN, acceleration m/s^2: the sensors' ranges (observation / SCALE is in [0, 1] / [-1, 1])"""
FAILED = "failed sensor"


def garic_config() -> tuple[Any, SimSetup]:
    cfg, _, _ = training_config(load_spec(CONFIG, expect="training").spec)
    assert isinstance(cfg.source, OnlineSource)
    return cfg, cfg.source.setup


def eval_setups(setup: SimSetup) -> dict[str, SimSetup]:
    out = {FAILED: with_fault_from_start(setup)}
    for h in HEALTHY:
        out[h] = setup_from_scenario(load_spec(resolve(h, "scenarios"), expect="scenario").spec)
    return out


# ----------------------------------------------------------------------------- PPO


def make_env(setup: SimSetup, reward: str) -> Any:
    """GripperEnv on the failed-sensor setup, observation scaled to the sensors' ranges, action in [-1, 1]."""
    import gymnasium
    from gymnasium import spaces

    from nfgrip_cli.gym import GripperEnv

    class FailedSensorEnv(gymnasium.Wrapper):
        def __init__(self) -> None:
            super().__init__(GripperEnv(scenario=with_fault_from_start(setup)))
            self.vmax = float(setup.gripper.voltage_limit_v)
            self.period = float(setup.control_period_s)
            self.observation_space = spaces.Box(
                np.array([0, 0, -1], np.float32), np.array([1, 1, 1], np.float32), dtype=np.float32
            )
            self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
            self.episodes: list[tuple[bool, float]] = []
            """(held, simulated seconds) of every finished training episode"""
            self._steps = 0

        def _scale(self, obs: Any) -> Any:
            return (np.asarray(obs, dtype=np.float64) / SCALE).astype(np.float32)

        def reset(self, **kw: Any) -> Any:
            obs, info = self.env.reset(**kw)
            self._steps = 0
            return self._scale(obs), info

        def step(self, action: Any) -> Any:
            v = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * self.vmax
            obs, r, term, trunc, info = self.env.step(v)
            self._steps += 1
            if reward == "slip":
                r = -10.0 if term else -float(info["readings"][0]) * self.period
            if term or trunc:
                self.episodes.append((not term, self._steps * self.period))
            return self._scale(obs), float(r), term, trunc, info

    return FailedSensorEnv()


class PolicyController:
    """A trained SB3 policy as an nfgrip controller (loop signals -> volts), deterministic."""

    def __init__(self, model: Any, vmax: float):
        self.model, self.vmax = model, vmax

    def __call__(self, signals: Any) -> Any:
        obs = np.stack([np.asarray(signals[k], dtype=float) for k in ("slip", "force", "acceleration")], axis=-1)
        act, _ = self.model.predict((obs / SCALE).astype(np.float32), deterministic=True)
        return np.clip(np.asarray(act, dtype=float).reshape(-1), -1.0, 1.0) * self.vmax


def demonstrations(cfg: Any, setup: SimSetup) -> tuple[Any, Any]:
    """(scaled observations, actions in [-1, 1]) of Table 5.1 (i) gripping the can, sensor healthy and
    failed from t = 0 (6 s each): the warm start's data (GARIC's start, as an MLP can copy it)."""
    from nfgrip_cli.gym import GripperEnv

    ctrl, vmax = NetworkController(cfg.init, "table 5.1 (i)"), float(setup.gripper.voltage_limit_v)
    X, Y = [], []
    for s in (dataclasses.replace(setup, faults=()), with_fault_from_start(setup)):
        env = GripperEnv(scenario=s)
        obs, info = env.reset(seed=0)
        done = False
        while not done:
            v = float(np.asarray(ctrl(info["signals"])).reshape(-1)[0])
            X.append(np.asarray(obs, dtype=np.float64) / SCALE)
            Y.append([v / vmax])
            obs, _, term, trunc, info = env.step(np.array([v]))
            done = term or trunc
    return np.array(X, dtype=np.float32), np.array(Y, dtype=np.float32)


def warm_start(model: Any, cfg: Any, setup: SimSetup) -> float:
    """Behaviour cloning of Table 5.1 (i) into the policy's mean (Adam, 2,000 full-batch steps, MSE), then
    the policy's sigma set to GARIC's 0.25 V; returns the final MSE in V^2."""
    import torch

    X, Y = demonstrations(cfg, setup)
    obs, target = torch.as_tensor(X), torch.as_tensor(Y)
    pol = model.policy
    opt = torch.optim.Adam(pol.parameters(), lr=1e-3)
    for _ in range(2000):
        mean = pol.get_distribution(obs).distribution.mean
        loss = ((mean - target) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    vmax = float(setup.gripper.voltage_limit_v)
    with torch.no_grad():
        pol.log_std.fill_(float(np.log(0.25 / vmax)))
    return float(loss.detach()) * vmax**2


def judge(ctrl: Any, setup: SimSetup) -> dict[str, bool]:
    grid = run_grid(eval_setups(setup), {"c": ctrl}, [0])
    return {name: bool(grid.metrics[(name, "c")].held[0]) for name in eval_setups(setup)}


def run_ppo(seed: int, steps: int, reward: str, warm: bool = False) -> dict[str, Any]:
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    torch.manual_seed(seed)
    warnings.filterwarnings("ignore", message=".*mini-batch size.*")
    cfg, setup = garic_config()
    env = make_env(setup, reward)
    t0 = time.perf_counter()
    model = PPO("MlpPolicy", env, n_steps=setup.n_control_steps, batch_size=64, seed=seed, device="cpu", verbose=0)
    ctrl = PolicyController(model, float(setup.gripper.voltage_limit_v))
    bc_mse, before = None, None
    if warm:
        bc_mse = warm_start(model, cfg, setup)
        before = judge(ctrl, setup)
    env.reset(seed=seed)
    model.learn(total_timesteps=steps)
    train_s = time.perf_counter() - t0
    held = judge(ctrl, setup)
    pol = model.policy
    n_value = sum(p.numel() for n, p in pol.named_parameters() if "value" in n or "vf" in n)
    n_all = sum(p.numel() for p in pol.parameters())
    return {
        "seed": seed,
        "steps": int(model.num_timesteps),
        "episodes": list(env.episodes),
        "held": held,
        "params_policy": n_all - n_value,
        "params_value": n_value,
        "train_s": train_s,
        "bc_mse": bc_mse,
        "held_before": before,
    }


# ----------------------------------------------------------------------------- GARIC


def run_garic(seeds: list[int], interactions: int, checkpoints: list[int]) -> dict[int, dict[str, Any]]:
    """One GARIC trial of ``interactions`` interactions per seed (all seeds as one batch, as ``nfgrip
    compare`` runs them), its greedy controllers judged after each interaction count in ``checkpoints``.

    A trial is deterministic and does not look ahead, so its first 8 interactions are the 8-interaction
    trial of ``nfgrip compare --interactions 8``: one long trial gives both budgets."""
    from nfgrip_cli.learn.garic import train_garic
    from nfgrip_cli.learn.online.loop import InteractionLog

    cfg, setup = garic_config()
    period = setup.control_period_s
    ev = eval_setups(setup)
    w0 = np.asarray(cfg.init.weights)
    logs: list[InteractionLog] = []
    out: dict[int, dict[str, Any]] = {}
    t0 = time.perf_counter()

    def after(log: InteractionLog, st: Any) -> None:
        logs.append(log)
        n = log.index + 1
        if n not in checkpoints:
            return
        models = [st.actor.model_of(b) for b in range(len(seeds))]
        pairs = enumerate(zip(models, seeds, strict=True))
        ctrls = {str(b): NetworkController(m, f"garic seed {s}") for b, (m, s) in pairs}
        grid = run_grid(ev, ctrls, [0])
        out[n] = {
            "held_log": np.array([lg.held for lg in logs], dtype=bool),  # (interactions, seeds)
            "held": {k: np.array([bool(grid.metrics[(k, c)].held[0]) for c in ctrls]) for k in ev},
            "diverged": np.asarray(log.diverged),
            "changed": [int(np.sum(np.abs(np.asarray(m.weights) - w0) > 0.01)) for m in models],
            "cells": int(w0.size),
            "rules": int(w0.shape[0]),
            "top": rule_changes([w0], [np.asarray(models[0].weights)], models[0], top=3),
            "wall_s": time.perf_counter() - t0,
        }

    reward = lambda b: SlipReward(period, cfg.source.failure_reward)  # noqa: E731
    train_garic(cfg.init, sensor_failure_schedule(setup), interactions, cfg.garic, seeds, reward=reward, callback=after)
    return out


# ----------------------------------------------------------------------------- report


def _med(xs: list[float]) -> str:
    return "never" if not xs else f"{statistics.median(xs):g}"


def summarise_ppo(runs: list[dict[str, Any]], last: int) -> dict[str, str]:
    firsts, secs, tails = [], [], []
    for r in runs:
        eps = r["episodes"]
        k = next((i for i, (h, _) in enumerate(eps) if h), None)
        if k is not None:
            firsts.append(k + 1)
            secs.append(round(sum(t for _, t in eps[:k]), 1))
        tail = eps[-last:]
        tails.append(sum(h for h, _ in tail) / max(len(tail), 1))
    n = len(runs)
    per = ", ".join(f"{r['seed']}: {len(r['episodes'])} ep" for r in runs)
    return {
        "recovered": f"{len(firsts)}/{n}",
        "first": f"{_med([float(x) for x in firsts])} (episodes; {_med(secs)} s)" if firsts else "never",
        "tail": f"{np.mean(tails):.2f} (last {last} episodes)",
        "episodes": per,
        **{k: f"{sum(r['held'][k] for r in runs)}/{n}" for k in runs[0]["held"]},
    }


def summarise_garic(g: dict[str, Any], last: int) -> dict[str, str]:
    held = np.asarray(g["held_log"], dtype=bool)  # (interactions, seeds)
    n = held.shape[1]
    firsts, secs = [], []
    for b in range(n):
        after = [i for i in range(1, held.shape[0]) if held[i, b]]
        if after:
            firsts.append(after[0])  # 1 = the first interaction after the failure
            secs.append(0.5 + 6.0 * (after[0] - 1))
    tail = held[-last:]
    return {
        "recovered": f"{len(firsts)}/{n}",
        "first": f"{_med([float(x) for x in firsts])} (interactions after; {_med(secs)} s)" if firsts else "never",
        "tail": f"{tail.mean():.2f} (last {tail.shape[0]} interaction{'s' if tail.shape[0] > 1 else ''})",
        **{k: f"{int(np.sum(v))}/{n}" for k, v in g["held"].items()},
    }


def main() -> int:
    print(machine_line(), flush=True)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--reward", choices=("slip", "mdp"), default="slip")
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--only", choices=("ppo", "garic"), help="run one learner only")
    ap.add_argument("--warm-start", action="store_true", help="PPO from Table 5.1 (i) by behaviour cloning")
    args = ap.parse_args()
    _, setup = garic_config()
    per = setup.n_control_steps  # 353 control steps in a 6 s interaction
    budgets = {"a": (8, 8 * per)}
    if not args.skip_large:
        n = round(args.minutes * 60 / 6.0)
        budgets["b"] = (n, n * per)
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    longest = max(n for n, _ in budgets.values())
    checkpoints = sorted({n for n, _ in budgets.values()} | {c for c in (20, 50, 100, 150, 200) if c < longest})
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        ppo_f: dict[str, Any] = {}
        for k in sorted(budgets, reverse=True):  # the long runs first: the shortest makespan on 2 processes
            if args.only != "garic":
                ppo_f[k] = [pool.submit(run_ppo, s, budgets[k][1], args.reward, args.warm_start) for s in seeds]
        garic_f = pool.submit(run_garic, seeds, longest, checkpoints) if args.only != "ppo" else None
        ppo = {k: [f.result() for f in fs] for k, fs in ppo_f.items()}
        trial = garic_f.result() if garic_f is not None else {}
        garic = {k: trial[n] for k, (n, _) in budgets.items() if n in trial}
    wall = time.perf_counter() - t0
    cols = ("recovered", "first", "tail", FAILED, *HEALTHY)
    print(
        f"PPO (SB3 defaults, n_steps {per}) vs GARIC (eligibility constants), sensor-failure protocol, "
        f"seeds {seeds[0]}-{seeds[-1]}, reward {args.reward} (GARIC: slip)"
    )
    print(
        "| budget | method | recovered | first held after the failure (median) | held at the end | "
        f"greedy: {FAILED} | {HEALTHY[0]} | {HEALTHY[1]} |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for k, (n, steps) in budgets.items():
        label = f"({k}) {n * 6.0:g} s = {steps:,} steps"
        last = 1 if k == "a" else 10
        rows = {}
        if k in garic:
            rows["GARIC"] = summarise_garic(garic[k], last)
        if k in ppo:
            rows["PPO"] = summarise_ppo(ppo[k], last)
        for name, row in rows.items():
            print(f"| {label} | {name} | " + " | ".join(row[c] for c in cols) + " |")
    print()
    for k in budgets:
        if k in garic:
            g = garic[k]
            held = np.asarray(g["held_log"], dtype=float)
            blocks = [f"{held[i : i + 25].mean():.2f}" for i in range(0, held.shape[0], 25)]
            print(
                f"({k}) GARIC: {g['rules']} rules x {g['cells'] // g['rules']} confidences = {g['cells']}; cells "
                f"moved > 0.01 per seed {g['changed']}; critic diverged {int(np.sum(g['diverged']))}; seed 0's "
                f"largest changes: {g['top']}; {g['wall_s']:.1f} s wall"
            )
            if len(blocks) > 1:
                print(f"    held fraction per 25 interactions: {' '.join(blocks)}")
        if k in ppo:
            p = ppo[k]
            tails = [np.mean([t for _, t in r["episodes"][-10:]]) for r in p]
            print(
                f"({k}) PPO: policy MLP {p[0]['params_policy']:,} parameters (+ value MLP {p[0]['params_value']:,}); "
                f"episodes per seed {[len(r['episodes']) for r in p]}; mean length of the last 10 "
                f"{[round(float(x), 2) for x in tails]} s; train wall per seed {[round(r['train_s'], 1) for r in p]} s"
            )
            for r in p:
                t = np.cumsum([d for _, d in r["episodes"]])
                ok = np.array([h for h, _ in r["episodes"]], dtype=float)
                chunks = [ok[(t > a) & (t <= a + 150.0)] for a in np.arange(0.0, t[-1], 150.0)] if len(t) else []
                if len(chunks) > 1:
                    fr = " ".join(f"{b.mean():.2f}" if b.size else "-" for b in chunks)
                    print(f"    seed {r['seed']}: held fraction of the episodes per 150 simulated s: {fr}")
            if p[0]["bc_mse"] is not None:
                before = {k: sum(r["held_before"][k] for r in p) for k in p[0]["held_before"]}
                print(
                    f"    warm start: behaviour-cloning MSE {[round(r['bc_mse'], 3) for r in p]} V^2; held before "
                    f"PPO ({FAILED}/{'/'.join(HEALTHY)}): {'/'.join(str(v) for v in before.values())} of {len(p)}"
                )
    if len(trial) > 2:
        parts = [
            f"{n}: " + "/".join(str(int(np.sum(t["held"][k]))) for k in (FAILED, *HEALTHY)) for n, t in trial.items()
        ]
        print(f"GARIC greedy after N interactions, held ({FAILED}/{'/'.join(HEALTHY)}): {', '.join(parts)}")
    print(f"total wall {wall:.1f} s ({args.jobs} processes, {os.cpu_count()} CPUs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
