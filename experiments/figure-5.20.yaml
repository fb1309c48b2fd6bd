kind: experiment
name: figure-5.20
title: The hierarchical controller needs 188 possible rules, not 800, and does slightly better
reproduces: Figure 5.20
claims: ["5"]
quote: >-
  "The total possible number of rules of the entire network is equal to 188. Accordingly, there has been
  a considerable reduction of the rule base in comparison with the approach of Section 5.6.2." ...
  "The neurofuzzy hierarchical system was not only able to reduce the number of rules but also give a
  slight improvement in the system performance." (Section 5.6.3)
figure: "5.20"
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: feedback
    label: (ii) acceleration feedback (Table 5.3 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.3
    minutes: 38
  - id: hierarchy
    label: (iii) hierarchy (Tables 5.4 and 5.5 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: hierarchy-5.4-5.5
    minutes: 30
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
