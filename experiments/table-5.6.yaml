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
tables:
  - title: "Table 5.6: the acceleration limiter, controller (2) (force x applied voltage -> |a_max|)"
    printed: table-5.6
