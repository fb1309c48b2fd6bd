kind: study
name: hybrid-transfer
description: >-
  Claim 3's hybrid over its transfer rule and threshold (the chapter's 5 %, and 10 %): eq. (3) as printed
  (chapter: w <- 0.95 w_SLN where the networks agree within the threshold), replace (w <- w_SLN where
  they agree), or step (not the chapter's: every confidence a step of at most the threshold toward
  w_SLN), on Table 5.1's hybrid run (from Table 5.1 (i), the sensor-failure protocol, 8 interactions).
base: {experiment: ../experiments/table-5.1.yaml, run: hybrid}
grid:
  - field: hybrid.transfer
    values: [chapter, replace, step]
  - field: hybrid.threshold
    values: [0.05, 0.1]
seed: 0
seeds: 20
seed_block: 10
conditions: []
metric: held_5
