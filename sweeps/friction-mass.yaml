kind: sweep
name: friction-mass
description: >-
  Table 5.1 (i) and Table 5.2 on the standard pattern (+10 N and -10 N pulses, +-20 m/s^2 arm blocks)
  over kinetic friction x object mass: where does the grip survive the arm's acceleration?
scenario: standard                         # a path relative to this file, or a shipped name
controllers: [table-5.1-supervised, table-5.2]
parameters:                                # every combination is one setup
  - path: object.mu_kinetic                # mu_static stays 0.91 (mu_kinetic must not exceed it)
    values: {from: 0.71, to: 0.91, steps: 5}
  - path: object.mass_kg
    values: [0.05, 0.075, 0.1, 0.125, 0.15]
seed: 0
seeds: 1                                   # the standard pattern has no random elements
metrics: [held, slip_total_mm, slip_phase_mm.acceleration, peak_force_mn, dropped_at_s]
