kind: study
name: hybrid-transfer
description: >-
  Claim 3's hybrid over its transfer rule (eq. (3) as printed, w <- 0.95 w_SLN where the networks agree
  within the threshold; or replace, w <- w_SLN) and the agreement threshold (the chapter's 5 %, and 10 %),
  on Table 5.1's hybrid run (from Table 5.1 (i), the sensor-failure protocol, 8 interactions).
base: {experiment: ../experiments/table-5.1.yaml, run: hybrid}
grid:
  - field: hybrid.transfer
    values: [chapter, replace]
  - field: hybrid.threshold
    values: [0.05, 0.1]
seed: 0
seeds: 20
seed_block: 10
conditions: []
metric: held_5
