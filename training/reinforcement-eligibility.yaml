kind: training
name: reinforcement-eligibility
description: >
  GARIC with the sign-consistent alternatives that a feasibility study found to learn (issue 9's
  evidence), each a named option: +r in eq. (2) and ±1 in sgn(); gamma from a 0.5 s horizon instead of
  0.47 per period (a 23 ms horizon); critic rates 0.05; the actor rule dW = eta r̂ e with an eligibility
  trace of the SAM perturbation times du/dW over 0.3 s, eta 0.1; exploration 0.25 V x min(exp(-r̂), 2)
  held for 0.1 s; r̂ clipped to ±2. Across interactions the rates (eta, beta1, beta2) and the
  exploration scale decay as 1 / (1 + i / 25) in interaction i: with constant rates the table drifts
  over the chapter's 30 minutes (benchmarks/drift.py, 20 seeds: the hold rate falls from 0.65 to 0.01
  per 25 interactions; with the decay, N from 10 to 100, it ends at 0.87-0.96). The actor's update pairs
  the TD error with the s and du/dW of the period whose action it scores (pairing: current; nfgrip's
  default pairs it with the period before).
method: reinforcement
init: table-5.1-supervised
reinforcement:
  scenario: sensor-failure
  protocol: sensor-failure
  interactions: 10
  interaction_s: 6.0
  reward: slip
  reinforcement_sign: garic
  sgn: garic
  horizon_s: 0.5
  beta1: 0.05
  beta2: 0.05
  eta: 0.1
  actor: output
  trace_s: 0.3
  sigma0_v: 0.25
  sigma_max: 2.0
  rhat_clip: 2.0
  hold_s: 0.1
  decay_interactions: 25
  exploration_decay_interactions: 25
  pairing: current
seed: 0
