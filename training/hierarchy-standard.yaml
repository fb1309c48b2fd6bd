kind: training
name: hierarchy-standard
description: >
  Section 5.6.3: the hierarchical controller (subnetworks A and B, Tables 5.4 and 5.5 to start) trained
  together on-line by GARIC on the standard pattern (pulses at 3 and 5 s, arm accelerations 6-10 s), one
  whole pattern per interaction; the chapter trained it for 30 minutes (about 171 interactions of 10.5 s).
  One critic with slip, force, voltage and acceleration (Figure 5.14's inputs) scores both subnetworks
  (the chapter gives B its own critic, Figure 5.19). The eligibility alternatives of
  reinforcement-eligibility.yaml, with its decay of the rates and the exploration across interactions
  (1 / (1 + i / 25); without it the hierarchy drifts: 23.2 mm of slip under acceleration after 30
  minutes against 4.4 mm with it, benchmarks/drift.py) and its pairing of the TD error with the period
  whose action it scores; the reward is minus the measured slip distance.
method: reinforcement
init: hierarchy-5.4-5.5
reinforcement:
  scenario: standard
  protocol: repeat
  interactions: 171
  interaction_s: 10.5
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
