kind: study
name: accel-threshold
description: >-
  Claims 4-6 over the arm's acceleration and the object's mass: the printed Section 5.6 controllers
  (Table 5.2 without acceleration feedback, Table 5.3 with it, the hierarchy of Table 5.4) judged greedy
  on the standard pattern with every acceleration block at 16-26 m/s^2 and a can of 80-120 g. The
  controllers run as printed (method frozen, one interaction), so each cell measures the controller, not
  a learner: the slip in mm during the arm's acceleration phases.
base: {experiment: ../experiments/figure-5.16.yaml, run: feedback}
set:
  method: frozen
  reinforcement.interactions: 1
grid:
  - field: scenario.accel_m_s2
    values: {from: 16, to: 26, steps: 6}
  - field: scenario.mass_kg
    values: [0.08, 0.09, 0.1, 0.11, 0.12]
  - field: init
    values: [table-5.2, table-5.3, table-5.4]
seed: 0
seeds: 4
seed_block: 4
conditions:
  - {name: standard, scenario: standard}
metric: "standard: accel_slip_mm"
