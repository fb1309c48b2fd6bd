kind: experiment
name: table-5.2
title: "The controller without acceleration feedback"
reproduces: Table 5.2
claims: ["7"]
quote: >-
  "The rule base and confidences obtained after training the neurofuzzy controller without accelerometer
  for 20 minutes, after which time learning had stabilised, are shown in Table 5.2." (Section 5.6.1)
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: no-feedback
    label: (i) no acceleration feedback (Table 5.2 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.2
    minutes: 20
  - id: no-feedback-uniform
    label: (i) no acceleration feedback from uniform confidences (claim 7's control)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.2
    start: uniform
    minutes: 20
tables:
  - title: "Table 5.2: the controller without acceleration feedback"
    printed: table-5.2
    run: no-feedback
    uniform_run: no-feedback-uniform
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
