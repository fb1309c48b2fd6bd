# what is wrong: slip has no set 'XL'
# expect: rules[4].if.slip | 21 | unknown set 'XL' for input 'slip'
kind: rulebase
name: small
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, S, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, L]}
output:
  name: voltage
  unit: V
  sets: {Z: 0.0, S: 1.5, L: 3.9, VL: 4.45}
rules:
  - if: {slip: Z, force: Z}
    then: {L: 0.2, VL: 0.8}
  - if: {slip: Z, force: L}
    then: {Z: 1.0}
  - if: {slip: S, force: Z}
    then: {L: 0.3, VL: 0.7}
  - if: {slip: S, force: L}
    then: {Z: 0.5, S: 0.5}
  - if: {slip: XL, force: Z}
    then: {VL: 1.0}
  - if: {slip: L, force: L}
    then: {S: 0.4, L: 0.6}
