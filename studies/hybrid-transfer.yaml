kind: study
name: hybrid-transfer
description: >-
  Claim 3's hybrid as the chapter describes it against its declared ablations. The chapter's reading
  (hybrid.consequents: all, hybrid.transfer: chapter, hybrid.threshold: 0.05, hybrid.prelabelled: record,
  the shipped defaults): the background network (SLN) loads the ASN's confidences and learns from the
  simulated operator's demonstrations plus the good windows over the whole rule grid of Figure 5.9 (every
  output set in every antecedent cell, as the ASN), until its error is at most 0.2 V^2; then eq. (3) as
  printed (w <- 0.95 w_SLN where the two agree within 5 %). The ablations: consequents: listed (the SLN
  and the ASN limited to the consequents Table 5.1 (i) lists; its error on the demonstrations sits at
  about the 0.2 V^2 stop, so most retrainings run to max_epochs), transfer: replace (w <- w_SLN where they agree) and transfer: step (not the
  chapter's: every confidence a step of at most the threshold toward w_SLN). Each from Table 5.1 (i), the
  sensor-failure protocol, after 0 or 10 healthy interactions (the background network learns only once a
  good window lands, so with none before the fault it has not acted by the first interaction after it).
  held_2 is the first interaction after the fault.
base: {experiment: ../experiments/table-5.1.yaml, run: hybrid}
set:
  reinforcement.interactions: 18
grid:
  - field: hybrid.consequents
    values: [all, listed]
  - field: hybrid.transfer
    values: [chapter, replace, step]
  - field: reinforcement.healthy_interactions
    values: [0, 10]
seed: 0
seeds: 20
seed_block: 10
conditions: []
metric: held_2
