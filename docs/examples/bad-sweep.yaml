kind: sweep
name: bad-sweep
scenario: standard
parameters:
  - path: "faults[0].value"
    values: [2.0, 3.0]
  - path: object.mass_kg
    values: [0.1, -1]
controllers: [table-5.1-supervised]
metrics:
  - held
  - slip_phase_mm.pulse_3
