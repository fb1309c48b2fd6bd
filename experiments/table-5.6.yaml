kind: experiment
name: table-5.6
title: "The acceleration limiter, controller (2) (force x applied voltage -> |a_max|)"
reproduces: Table 5.6
claims: ["7"]
quote: >-
  "Table 5.6 shows the Neurofuzzy controller (2) rule base and rule confidences found after 45 minutes of
  reinforcement learning." (Section 5.6.4)
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: hierarchy
    label: (iii) hierarchy (Tables 5.4 and 5.5 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: hierarchy-5.4-5.5
    minutes: 30
  - id: limiter
    label: (iv) the limiter learned on the learned hierarchy (Table 5.6 to start, its own critic)
    method: limiter
    training: ../training/limiter-standard.yaml
    init: limiter-5.6
    controller_from: hierarchy
    minutes: 45
  - id: limiter-uniform
    label: (iv) the limiter learned on the learned hierarchy from uniform confidences (claim 7's control)
    method: limiter
    training: ../training/limiter-standard.yaml
    init: limiter-5.6
    start: uniform
    controller_from: hierarchy
    minutes: 45
tables:
  - title: "Table 5.6: the acceleration limiter, controller (2) (force x applied voltage -> |a_max|)"
    printed: table-5.6
    run: limiter
    uniform_run: limiter-uniform
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
