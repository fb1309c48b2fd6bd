kind: study
name: eta-sigma
description: >-
  Claim 2 (Figure 5.11) over the two constants of the eligibility actor that the chapter does not give:
  the actor rate eta and the exploration scale sigma0. Each cell is the figure's reinforcement run (the
  sign-consistent constants, from Table 5.1 (i), the sensor-failure protocol, 8 interactions) with that
  eta and sigma0; held_k is whether interaction k after the failure held. The cell with the highest mean
  held_5 over seeds 0-19 is chosen before the study runs and is run again on seeds 100-139.
base: {experiment: ../experiments/figure-5.11.yaml, run: reinforcement}
grid:
  - field: reinforcement.eta
    values: [0.05, 0.1, 0.2, 0.3, 0.5]
  - field: reinforcement.sigma0_v
    values: [0.25, 0.5, 1.0]
seed: 0
seeds: 40
seed_block: 10
conditions: []                        # judged on-line only: held per interaction
select:
  metric: held_5
  statistic: mean
  goal: max
  seeds: 20                           # seeds 0-19 choose the cell ...
  fresh: {seed: 100, seeds: 40}       # ... seeds 100-139 report it
