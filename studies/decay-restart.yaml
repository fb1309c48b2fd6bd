kind: study
name: decay-restart
description: >-
  Adaptation after long operation: the reinforcement run of Figure 5.11 (GARIC from Table 5.1 (i), the
  sign-consistent constants, the rates and the exploration decaying as 1 / (1 + i / 25)) after 30 healthy
  interactions, then the sensor-failure protocol (8 interactions from the one with the fault), with the
  decay's count i from the trial's start (decay_from: start, listed first: a tie keeps it) or restarted
  at each learner's failures (decay_from: failure). Chosen before the study runs: the cell with the
  higher mean held_5 (the 5th interaction counted from the one with the fault) over seeds 0-19, re-run
  on seeds 100-119.
base: {experiment: ../experiments/figure-5.11.yaml, run: reinforcement}
set:
  reinforcement.healthy_interactions: 30
  reinforcement.interactions: 38
grid:
  - field: reinforcement.decay_from
    values: [start, failure]
seed: 0
seeds: 20
seed_block: 10
conditions: []
select:
  metric: held_5
  statistic: mean
  goal: max
  seeds: 20
  fresh: {seed: 100, seeds: 20}
