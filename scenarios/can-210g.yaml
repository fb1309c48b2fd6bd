kind: scenario
name: can-210g
description: >
  A 210 g can like the real gripper's (Section 5.4.1): grip from open fingers, lift off at 1 s, then
  disturbances of two sizes to induce slip (+5 N at 3 s, -5 N at 4.5 s, +8 N at 6 s), no arm motion.
duration_s: 8.0
object: {mass_kg: 0.21, width_mm: 66.0}
gripper: {opening_mm: 71.0}
disturbances:
  pulses:
    - {start_s: 3.0, width_s: 0.002, force_n: 5.0}
    - {start_s: 4.5, width_s: 0.002, force_n: -5.0}
    - {start_s: 6.0, width_s: 0.002, force_n: 8.0}
