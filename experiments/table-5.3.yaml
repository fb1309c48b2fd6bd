kind: experiment
name: table-5.3
title: "The controller with acceleration feedback (slip x force x acceleration)"
reproduces: Table 5.3
claims: ["7"]
quote: >-
  "Table 5.3 shows the obtained rule base after training for 38 minutes, after which time learning had
  stabilised." (Section 5.6.2)
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: feedback
    label: (ii) acceleration feedback (Table 5.3 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.3
    minutes: 38
  - id: feedback-uniform
    label: (ii) acceleration feedback from uniform confidences (claim 7's control)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: table-5.3
    start: uniform
    minutes: 38
tables:
  - title: "Table 5.3: the controller with acceleration feedback (slip x force x acceleration)"
    printed: table-5.3
    run: feedback
    uniform_run: feedback-uniform
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
