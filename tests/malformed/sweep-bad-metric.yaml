# what is wrong: metric names that run_dict does not have
# expect: metrics[1] | 10 | unknown metric 'slip_mm'
# expect: metrics[2] | 11 | unknown slip phase 'pulse_0'
kind: sweep
name: bad-metric
controllers: [table-5.1-supervised]
parameters: [{path: object.mass_kg, values: [0.1]}]
metrics:
  - held
  - slip_mm
  - slip_phase_mm.pulse_0
