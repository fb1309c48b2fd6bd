kind: scenario
name: hold
description: Grip the 0.1 kg object and hold it; no disturbance, no arm motion.
duration_s: 6.0
object: {mass_kg: 0.1}
