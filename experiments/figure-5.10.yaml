kind: experiment
name: figure-5.10
title: The supervised controller grips normally and drops after the sensor failure
reproduces: Figure 5.10
claims: ["1"]
quote: >-
  "The solid line of Figure 5.10 shows typical performance of the supervised learning system under
  normal conditions; the dashed line shows operation when a sensor failure is introduced at about 5.5 s.
  The system learned how to perform under normal conditions but when there is a change in the
  environment, it is unable to adapt to this change unless re-trained with new data which include the
  change." (Section 5.5)
figure: "5.10"
seeds: 20
runs:
  - id: supervised
    label: supervised (Table 5.1 (i), frozen)
    method: frozen
    training: ../training/reinforcement-eligibility.yaml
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
