kind: scenario
name: section-5.5
description: >
  Section 5.5's experiments on the real gripper, normal conditions: a can with weights in it (150 g,
  heavier than the empty cans of the training data) gripped from open fingers, lifted off at 1 s, the
  gripper at rest (no arm motion); slip induced by hand, the major disturbance at 3 s (the chapter
  aligns its plots there): a push of six 2 ms knocks 40 ms apart, 2 N down, then a smaller upward
  push at 4.5 s. One 8 s interaction.
duration_s: 8.0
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
