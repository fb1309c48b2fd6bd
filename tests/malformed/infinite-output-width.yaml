# what is wrong: an output set of infinite width (eval printed voltage = 0 V)
# expect: output.sets.Z.width | 11 | finite number
kind: rulebase
name: wide
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, L]}
output:
  name: voltage
  unit: V
  sets:
    Z: {centre: 0.0, width: .inf}
    L: {centre: 3.9, width: 1.0}
rules:
  - if: {slip: Z}
    then: {L: 1.0}
  - if: {slip: L}
    then: {Z: 1.0}
