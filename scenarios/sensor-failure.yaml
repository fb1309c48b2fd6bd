kind: scenario
name: sensor-failure
description: >
  Section 5.5's "simulated sensor failure" (Figures 5.10-5.12): from 5.5 s the force sensor reads 3
  times the true force (a gain fault), so the controller believes it grips harder than it does. Otherwise
  as section-5.5: a can with weights in it (150 g,
  heavier than the empty cans of the training data) gripped from open fingers, lifted off at 1 s, the
  gripper at rest (no arm motion); slip induced by hand, the major disturbance at 3 s (the chapter
  aligns its plots there): a push of six 2 ms knocks 40 ms apart, 2 N down, then a smaller upward
  push at 4.5 s. One 12 s interaction: long enough after the fault for the grip to settle or fail (a
  run held only if it has settled at its end).
duration_s: 12.0
object: {mass_kg: 0.15}
disturbances:
  pulses:
    - {start_s: 3.00, width_s: 0.002, force_n: 2.0}
    - {start_s: 3.04, width_s: 0.002, force_n: 2.0}
    - {start_s: 3.08, width_s: 0.002, force_n: 2.0}
    - {start_s: 3.12, width_s: 0.002, force_n: 2.0}
    - {start_s: 3.16, width_s: 0.002, force_n: 2.0}
    - {start_s: 3.20, width_s: 0.002, force_n: 2.0}
    - {start_s: 4.50, width_s: 0.002, force_n: -1.5}
    - {start_s: 4.54, width_s: 0.002, force_n: -1.5}
    - {start_s: 4.58, width_s: 0.002, force_n: -1.5}
faults:
  - {sensor: force, kind: gain, value: 3.0, start_s: 5.5}
