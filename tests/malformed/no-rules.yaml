# what is wrong: a rule base without rules (validated; eval answered 0 V for every input)
# expect: rules | 11 | no rules: a rule base needs at least one
kind: rulebase
name: empty
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, S, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, L]}
output:
  name: voltage
  sets: {Z: 0.0, S: 1.5, L: 3.9}
rules: []
