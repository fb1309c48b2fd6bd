kind: experiment
name: table-5.4
title: "The hierarchy's subnetwork A (slip x force -> voltage)"
reproduces: Table 5.4
claims: ["7"]
quote: >-
  "Rule-base and rule confidences (in brackets) found after reinforcement learning for the neurofuzzy
  subnetwork A." (Table 5.4; Section 5.6.3: 30 minutes of training)
seeds: 20
quick: {seeds: 4, minutes_scale: 0.1}
runs:
  - id: hierarchy
    label: (iii) hierarchy (Tables 5.4 and 5.5 to start)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: hierarchy-5.4-5.5
    minutes: 30
  - id: hierarchy-uniform
    label: (iii) hierarchy from uniform confidences (claim 7's control)
    method: reinforcement
    training: ../training/hierarchy-standard.yaml
    init: hierarchy-5.4-5.5
    start: uniform
    minutes: 30
tables:
  - title: "Table 5.4: the hierarchy's subnetwork A (slip x force -> voltage)"
    printed: table-5.4
    run: hierarchy
    uniform_run: hierarchy-uniform
    part: a
# Fresh seeds: the studies that chose shipped settings (studies/) used seeds 0-19; the verdicts use 100 on.
seed: 100
