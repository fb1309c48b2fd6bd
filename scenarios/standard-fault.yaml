kind: scenario
name: standard-fault
description: >
  Section 5.6's standard pattern (arm accelerations from 6 s) with a force-sensor failure: from 5.5 s the force sensor
  reads 3 times the true force (a gain fault), so the controller believes it grips harder than it does.
duration_s: 10.5
object: {mass_kg: 0.1}
disturbances:
  pulses:
    - {start_s: 3.0, width_s: 0.003, force_n: 10.0}
    - {start_s: 5.0, width_s: 0.003, force_n: -10.0}
  acceleration:
    ramp_s: 0.1
    blocks:
      - {start_s: 6.0, end_s: 6.8, value_m_s2: 20.0}
      - {start_s: 7.0, end_s: 7.8, value_m_s2: -20.0}
      - {start_s: 8.0, end_s: 8.8, value_m_s2: 20.0}
      - {start_s: 9.0, end_s: 9.8, value_m_s2: -20.0}
faults:
  - {sensor: force, kind: gain, value: 3.0, start_s: 5.5}
