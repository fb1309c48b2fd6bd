# what is wrong: confidences given as a quoted number and as a boolean (were coerced silently)
# expect: rules[0].then.L | 14 | valid number
# expect: rules[0].then.VL | 14 | valid number
kind: rulebase
name: small
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, L]}
output:
  name: voltage
  unit: V
  sets: {Z: 0.0, L: 3.9, VL: 4.45}
rules:
  - if: {slip: Z}
    then: {L: "0.1", VL: true}
  - if: {slip: L}
    then: {Z: 1.0}
