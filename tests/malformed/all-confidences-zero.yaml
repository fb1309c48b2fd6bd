# what is wrong: every rule's confidences are 0: nothing can fire (validated; eval answered 0 V)
# expect: rules | 11 | every confidence is 0: no rule can fire
kind: rulebase
name: silent
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, L]}
output:
  name: voltage
  sets: {Z: 0.0, L: 3.9}
rules:
  - if: {slip: Z, force: Z}
    then: {L: 0.0, Z: 0.0}
  - if: {slip: Z, force: L}
    then: {Z: 0}
  - if: {slip: L, force: Z}
    then: {L: 0.0}
  - if: {slip: L, force: L}
    then: {Z: 0.0}
