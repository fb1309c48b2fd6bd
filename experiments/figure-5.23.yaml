kind: experiment
name: figure-5.23
title: Limiting the arm's acceleration removes the slip that acceleration causes
reproduces: Figure 5.23
claims: ["6"]
quote: >-
  "As illustrated by the dashed line in Figure 5.23(a), the hierarchical end effector controller was able
  to eliminate the object slippage due to end effector vertical acceleration." (Section 5.6.4; the
  chapter trains controller (2), Table 5.6, for 45 minutes after controller (1), which it freezes)
figure: "5.23"
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: hierarchy
    label: (iii) hierarchy (Tables 5.4 and 5.5 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: hierarchy-5.4-5.5
    minutes: 30
  - id: limiter
    label: (iv) the learned hierarchy + the limiter learned on it (Table 5.6 to start, its own critic)
    method: limiter
    training: ../training/limiter-standard.yaml
    init: limiter-5.6
    controller_from: hierarchy
    minutes: 45
  - id: limiter-printed
    label: the learned hierarchy + the printed Table 5.6 limiter
    method: reinforcement
    same_as: hierarchy
    limiter: table-5.6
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
