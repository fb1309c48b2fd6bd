kind: experiment
name: figure-5.11
title: Reinforcement learning drops right after the sensor failure and has learned to hold by the fifth interaction
reproduces: Figure 5.11
claims: ["2"]
quote: >-
  "As can be seen, during the first interaction following a failure, the object dropped just before
  6 s. ... By the fifth interaction after a failure, however, an appropriate control strategy has been
  learned. Effective force is applied to the object using a moderate motor voltage. The controller
  learns that it is not applying as much force as it 'thinks'." (Section 5.5)
figure: "5.11"
seeds: 20
runs:
  - id: reinforcement
    label: reinforcement (GARIC, sign-consistent constants)
    method: reinforcement
    training: ../training/reinforcement-eligibility.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
    healthy_interactions: [0, 10, 30]
  - id: reinforcement-chapter
    label: reinforcement (GARIC, the chapter's constants)
    method: reinforcement
    training: ../training/reinforcement-chapter.yaml
    init: table-5.1-supervised
    scenario: sensor-failure
    interactions: 8
conditions:
  - {name: section-5.5 (no fault), scenario: section-5.5}
  - {name: standard (no fault), scenario: standard}
  - {name: fault from the start, scenario: sensor-failure, fault_from_start: true, duration_s: 12.0}
  - {name: fault gain 4, scenario: sensor-failure, fault_from_start: true, duration_s: 12.0, fault_gain: 4.0}
  - {name: 210 g can, scenario: sensor-failure, fault_from_start: true, duration_s: 12.0, mass_kg: 0.21}
  - {name: pushes 1 s later, scenario: sensor-failure, fault_from_start: true, duration_s: 12.0, pulses_shift_s: 1.0}
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
