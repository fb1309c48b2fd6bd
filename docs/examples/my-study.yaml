kind: study
name: my-study
description: >-
  Claim 2's reinforcement run (Figure 5.11: the sign-consistent constants from Table 5.1 (i) on the
  sensor-failure protocol) at two actor rates, on 8 seeds, 6 interactions each: a small grid that runs
  in seconds, locally or on Ray.
base: {experiment: figure-5.11, run: reinforcement}
set:
  reinforcement.interactions: 6
grid:
  - field: reinforcement.eta
    values: [0.1, 0.3]
seed: 0
seeds: 8
seed_block: 4
conditions: []
select:
  metric: held_5
  statistic: mean
  goal: max
  seeds: 8
  fresh: {seed: 100, seeds: 4}
