kind: study
name: fault-onset
description: >-
  Claims 2 and 3 after healthy operation: 0, 10 or 30 interactions without the fault before the
  sensor-failure protocol starts, for the supervised table as it is (frozen), reinforcement (GARIC) and
  the hybrid, each from Table 5.1 (i) with the sign-consistent constants, and the decay of the rates and
  the exploration counted from the trial's start (decay_from: start) or from each learner's last failure
  (decay_from: failure; the frozen table does not learn, so its two cells are the same). Every cell runs 38
  interactions in all, so each has at least 8 after the fault (held_1, the interaction with the fault, ...
  held_8).
base: {experiment: ../experiments/table-5.1.yaml, run: reinforcement}
set:
  reinforcement.interactions: 38
grid:
  - field: method
    values: [frozen, reinforcement, hybrid]
  - field: reinforcement.healthy_interactions
    values: [0, 10, 30]
  - field: reinforcement.decay_from
    values: [start, failure]
seed: 0
seeds: 20
seed_block: 10
conditions: []
metric: held_5
