kind: scenario
name: standard
description: >
  The chapter's standard pattern (Sections 5.2.2 and 5.6): a 0.1 kg object, +10 N on the object at 3 s,
  -10 N at 5 s (3 ms pulses: the chapter's "transients"), and vertical end-effector accelerations
  between 6 and 10 s, positive and negative, in the manner of Figure 5.16(d): blocks of +-20 m/s^2.
  Pulse width and acceleration are the centre of the calibrated region (`nfgrip calibrate`).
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
