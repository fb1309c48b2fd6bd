# what is wrong: 600 s at 10 us physics steps is 60 million steps (bounded: one million)
# expect: duration_s | 5 | 60,000,000 steps, above the limit of 1,000,000
kind: scenario
name: steps
duration_s: 600
physics_step_s: 0.00001
control_period_s: 0.01
