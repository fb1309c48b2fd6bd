kind: experiment
name: table-5.1
title: "The rule confidences learned by (i) supervised, (ii) reinforcement and (iii) hybrid learning"
reproduces: Table 5.1
claims: ["7"]
quote: >-
  "For example, if the slip is large and the fingertip force is small, it means that we are in danger
  of dropping the object and the force must be increased rapidly by making the motor voltage very large.
  As can be seen in the table, this particular rule has a high confidence for all three learning
  strategies (0.9, 0.8 and 0.8 for (i), (ii) and (iii) respectively)." (Section 5.5)
seeds: 20
runs:
  - id: supervised-learning
    label: (i) supervised, from scratch on the simulated operator's demonstrations
    method: supervised
  - id: reinforcement
    label: (ii) reinforcement (GARIC from Table 5.1 (i), the sensor-failure trial)
    method: reinforcement
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
  - id: hybrid
    label: (iii) hybrid (from Table 5.1 (i), the sensor-failure trial)
    method: hybrid
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
  - id: reinforcement-uniform
    label: (ii) reinforcement from uniform confidences (claim 7's control)
    method: reinforcement
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    start: uniform
    scenario: sensor-failure
    interactions: 8
  - id: hybrid-uniform
    label: (iii) hybrid from uniform confidences (claim 7's control)
    method: hybrid
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    start: uniform
    scenario: sensor-failure
    interactions: 8
tables:
  - title: Table 5.1 (i), supervised
    printed: table-5.1-supervised
    run: supervised-learning
    named_cells: [{slip: L, force: Z, then: VVL}]
  - title: Table 5.1 (ii), reinforcement
    printed: table-5.1-reinforcement
    run: reinforcement
    uniform_run: reinforcement-uniform
    named_cells: [{slip: L, force: Z, then: VVL}]
  - title: Table 5.1 (iii), hybrid
    printed: table-5.1-hybrid
    run: hybrid
    uniform_run: hybrid-uniform
    named_cells: [{slip: L, force: Z, then: VVL}]
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
