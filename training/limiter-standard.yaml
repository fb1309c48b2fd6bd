kind: training
name: limiter-standard
description: >
  Section 5.6.4: controller (2) of Figure 5.21 (the acceleration limiter: force and the applied voltage
  -> |a_max|, Table 5.6 to start) trained on-line with its own critic (Figure 5.22: force, applied voltage,
  the arm's acceleration) while controller (1), the hierarchy of Tables 5.4/5.5, runs frozen ("controller
  (1) is trained first"). One whole standard pattern per interaction (10.5 s); the chapter's 45 minutes
  are 257 interactions. The reward is controller (1)'s slip reward minus a path cost of 0.5 per m/s of
  |a_d - a| integrated (one second of the arm held still against a 20 m/s^2 demand costs one failure):
  without it the best limit is 0 (the arm never moves, nothing slips). The plain `nfgrip train --method
  limiter` (no --config) starts from this file.
method: limiter
init: limiter-5.6
reinforcement:
  scenario: standard
  protocol: repeat
  interactions: 257
  interaction_s: 10.5
  reward: slip
  failure_reward: -10.0
limiter:
  start: file
  path_cost: 0.5
  horizon_s: 0.5
  beta1: 0.05
  beta2: 0.05
  eta: 0.05
  hidden: 5
  sgn: garic
  sigma0_m_s2: 2.0
  sigma_max: 2.0
  rhat_clip: 2.0
  trace_s: 0.3
  hold_s: 0.1
  critic_init: 0.1
  critic_slip: false
  critic_acceleration: magnitude
  critic_demand: false
  gate: true
seed: 0
