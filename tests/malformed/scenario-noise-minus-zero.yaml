# what is wrong: a noise fault with standard deviation -0.0 (validated, then crashed simulate)
# expect: faults[0].value | 6 | noise standard deviation must be > 0
kind: scenario
name: noise
faults:
  - {sensor: force, kind: noise, value: -0.0}
