kind: rulebase
name: table-5.2
source: "Table 5.2: reinforcement learning, controller without acceleration feedback"
description: "Two-input rule base (slip, fingertip force -> motor voltage) found by reinforcement learning for the simulated controller without acceleration feedback. The slip row printed \"AN\" in the chapter is read as VS (a typo)."
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, VS, S, M, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, S, M, L]}
output:
  name: voltage
  unit: V
  sets: {NVS: -0.75, Z: 0.0, VS: 0.75, S: 1.5, M: 2.7, L: 3.9, VL: 4.45, VVL: 5.0}
rules:
  - if: {slip: Z, force: Z}
    then: {VL: 0.4, VVL: 0.6}
  - if: {slip: Z, force: S}
    then: {M: 0.4, L: 0.6}
  - if: {slip: Z, force: M}
    then: {NVS: 0.4, Z: 0.6}
  - if: {slip: Z, force: L}
    then: {NVS: 0.8, Z: 0.2}
  - if: {slip: VS, force: Z}
    then: {L: 0.2, VL: 0.8}
  - if: {slip: VS, force: S}
    then: {S: 0.25, M: 0.5, L: 0.25}
  - if: {slip: VS, force: M}
    then: {Z: 0.3, VS: 0.6, S: 0.1}
  - if: {slip: VS, force: L}
    then: {Z: 0.8, VS: 0.2}
  - if: {slip: S, force: Z}
    then: {M: 0.2, L: 0.6, VL: 0.2}
  - if: {slip: S, force: S}
    then: {M: 0.3, L: 0.7}
  - if: {slip: S, force: M}
    then: {S: 0.4, M: 0.6}
  - if: {slip: S, force: L}
    then: {VS: 0.5, S: 0.5}
  - if: {slip: M, force: Z}
    then: {L: 0.1, VL: 0.8, VVL: 0.1}
  - if: {slip: M, force: S}
    then: {L: 0.3, VL: 0.7}
  - if: {slip: M, force: M}
    then: {M: 0.3, L: 0.6, VL: 0.1}
  - if: {slip: M, force: L}
    then: {S: 0.4, M: 0.6}
  - if: {slip: L, force: Z}
    then: {VL: 0.2, VVL: 0.8}
  - if: {slip: L, force: S}
    then: {L: 0.1, VL: 0.9}
  - if: {slip: L, force: M}
    then: {L: 0.7, VL: 0.3}
  - if: {slip: L, force: L}
    then: {M: 0.8, L: 0.2}
