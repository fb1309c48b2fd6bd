kind: experiment
name: figure-5.12
title: The hybrid holds in the first interaction after the sensor failure, where supervised fails
reproduces: Figure 5.12
claims: ["3"]
quote: >-
  "Figure 5.12 shows the performance of the hybrid trained system during the first interaction after a
  failure (solid line) and compares it with the performance of the system trained with supervised
  learning (dashed line). ... It is clear that the hybrid trained system is able to adapt itself to this
  disturbance where the supervised trained system is unable to adapt and fails, dropping the object."
  (Section 5.5)
figure: "5.12"
seeds: 20
runs:
  - id: supervised
    label: supervised (Table 5.1 (i), frozen)
    method: frozen
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
    healthy_interactions: [0, 10, 30]
  - id: supervised-learning
    label: supervised learning from scratch on the simulated operator's demonstrations (seed k's)
    method: supervised
  - id: supervised-learned
    label: supervised (the table learned from the hybrid's pre-labelled demonstrations, frozen)
    method: frozen
    controller_from: supervised-learning
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
    healthy_interactions: [0, 10, 30]
  - id: reinforcement
    label: reinforcement (GARIC, sign-consistent constants)
    method: reinforcement
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
    healthy_interactions: [0, 10, 30]
  - id: hybrid
    label: hybrid (GARIC + background supervised network)
    method: hybrid
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
    healthy_interactions: [0, 10, 30]
conditions:
  - {name: section-5.5 (no fault), scenario: section-5.5}
  - {name: standard (no fault), scenario: standard}
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
