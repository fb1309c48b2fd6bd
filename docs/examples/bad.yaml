kind: rulebase
name: bad
source: "Table 5.1, confidences (i): off-line supervised learning"
description: "Two-input gripper rule base (slip, fingertip force -> motor voltage) with the rule confidences found by off-line supervised training. Every consequent printed in a cell is kept, including zero confidences."
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, VS, S, M, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, S, M, L]}
output:
  name: voltage
  unit: V
  sets: {NVS: -0.75, Z: 0.0, VS: 0.75, S: 1.5, M: 2.7, L: 3.9, VL: 4.45, VVL: 5.0}
rules:
  - if: {slip: Z, force: Z}
    then: {L: 0.0, VL: 0.1, VVL: 0.9}
  - if: {slip: Z, force: S}
    then: {S: 0.05, M: 0.1, L: 0.8, VL: 0.05}
  - if: {slip: Z, force: M}
    then: {NVS: 0.2, Z: 0.8}
  - if: {slip: Z, force: L}
    then: {NVS: 0.9, Z: 0.1}
  - if: {slip: VS, force: Z}
    then: {L: 0.2, VL: 1.4, VVL: 0.1}
  - if: {slip: VS, force: S}
    then: {S: 0.3, M: 0.6, L: 0.1}
  - if: {slip: VS, force: M}
    then: {Z: 0.1, VS: 0.9, S: 0.0}
  - if: {slip: VS, force: L}
    then: {NVS: 0.0, Z: 0.75, VS: 0.25}
  - if: {slip: XL, force: Z}
    then: {M: 0.2, L: 0.8, VL: 0.0}
  - if: {slip: S, force: S}
    then: {M: 0.25, L: 0.65, VL: 0.1}
  - if: {slip: S, force: M}
    then: {S: 0.4, M: 0.6}
  - if: {slip: S, force: L}
    then: {VS: 0.4, S: 0.6}
  - if: {slip: M, force: Z}
    then: {L: 0.08, VL: 0.9, VVL: 0.02}
  - if: {slip: M, force: S}
    then: {L: 0.2, VL: 0.8}
  - if: {slip: M, force: M}
    then: {M: 0.3, L: 0.7, VL: 0.0}
  - if: {slip: M, force: L}
    then: {S: 0.3, M: 0.7, L: 0.0}
  - if: {slip: L, force: Z}
    then: {VL: 0.1, VVL: 0.9}
  - if: {slip: L, force: S}
    then: {L: 0.1, VL: 0.9}
  - if: {slip: L, force: M}
    then: {L: 0.8, VL: 0.2}
  - if: {slip: L, force: L}
    then: {S: 0.0, M: 0.9, L: 0.1}
