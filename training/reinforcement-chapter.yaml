kind: training
name: reinforcement-chapter
description: >
  GARIC on-line on the sensor-failure protocol with the chapter's constants taken literally (Section
  5.4.2): gamma 0.47 per 17 ms period, beta1 0.68, beta2 0.45, eta = m = 0.75, eq. (2) with -r as printed,
  sgn() in {0, 1}, exploration sigma = exp(-r̂) volts unclipped, eq. (1) through dv/dw.
method: reinforcement
init: table-5.1-supervised
reinforcement:
  scenario: sensor-failure
  protocol: sensor-failure
  interactions: 10
  interaction_s: 6.0
  reward: slip
seed: 0
