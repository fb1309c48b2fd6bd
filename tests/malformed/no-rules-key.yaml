# what is wrong: no rules key at all: no rules (validated; eval answered 0 V for every input)
# expect: rules | 3 | no rules: a rule base needs at least one
kind: rulebase
name: empty
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, S, L]}
output:
  name: voltage
  sets: {Z: 0.0, S: 1.5, L: 3.9}
