kind: experiment
name: figure-5.16
title: Acceleration feedback reduces the slip under the arm's accelerations
reproduces: Figure 5.16
claims: ["4"]
quote: >-
  "The neurofuzzy controller with acceleration feedback increase the motor terminal voltage and so the
  applied force when the end effector starts accelerating, and does so earlier than the system without
  such feedback ... This reduces the extent of the slippage ... The system prevents almost perfectly the
  object slippage due to negative acceleration: Only the positive acceleration is able to induce
  significant slip." (Section 5.6.2)
figure: "5.16"
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: no-feedback
    label: (i) no acceleration feedback (Table 5.2 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.2
    minutes: 20
  - id: feedback
    label: (ii) acceleration feedback (Table 5.3 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.3
    minutes: 38
conditions:
  - {name: standard, scenario: standard}
  - {name: 90 g at +-24 m/s2 (in the slip band), scenario: standard, mass_kg: 0.09, accel_m_s2: 24.0}
  - {name: 110 g at +-18 m/s2 (in the slip band), scenario: standard, mass_kg: 0.11, accel_m_s2: 18.0}
  - {name: 80 g at +-22 m/s2 (below the band), scenario: standard, mass_kg: 0.08, accel_m_s2: 22.0}
  - {name: 120 g at +-18 m/s2 (above the band), scenario: standard, mass_kg: 0.12, accel_m_s2: 18.0}
  - {name: mu_s 0.88 (less friction), scenario: standard, mu_static: 0.88}
  - {name: mu_s 0.94 (more friction), scenario: standard, mu_static: 0.94}
thresholds:
  # claims 4-6 where they can be decided: every run judged on the standard pattern with every block at
  # 14-30 m/s^2 (step 1) for each mass; a* is the smallest height whose acceleration phase slips >= 1 mm
  scenario: standard
  from_m_s2: 14
  to_m_s2: 30
  step_m_s2: 1
  masses_kg: [0.08, 0.09, 0.1, 0.11, 0.12]
  core_mass_kg: 0.1
  slip_mm: 1.0
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
