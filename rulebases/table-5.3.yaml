kind: rulebase
name: table-5.3
source: "Table 5.3: three-input controller with accelerometer, reinforcement learning"
description: "Three-input rule base (slip, applied force, end effector vertical acceleration -> motor voltage). The five bracketed values of each printed consequent are read as acceleration NL, NS, Z, S, L (the caption's reading; the body text says applied force Z, S, M, L, which cannot be since force is a table column and there are five values). Zero confidences are kept. The slip row printed \"AN\" in the chapter is read as VS (a typo)."
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, VS, S, M, L]}
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, S, M, L]}
  - {name: acceleration, unit: m/s^2, range: [-20, 20], sets: [NL, NS, Z, S, L]}
output:
  name: voltage
  unit: V
  sets: {NVS: -0.75, Z: 0.0, VS: 0.75, S: 1.5, M: 2.7, L: 3.9, VL: 4.45, VVL: 5.0}
rules:
  - if: {slip: Z, force: Z, acceleration: NL}
    then: {VL: 0.3, VVL: 0.7}
  - if: {slip: Z, force: Z, acceleration: NS}
    then: {VL: 0.4, VVL: 0.6}
  - if: {slip: Z, force: Z, acceleration: Z}
    then: {VL: 0.4, VVL: 0.6}
  - if: {slip: Z, force: Z, acceleration: S}
    then: {VL: 0.3, VVL: 0.7}
  - if: {slip: Z, force: Z, acceleration: L}
    then: {VL: 0.25, VVL: 0.75}
  - if: {slip: Z, force: S, acceleration: NL}
    then: {M: 0.1, L: 0.9, VL: 0.0}
  - if: {slip: Z, force: S, acceleration: NS}
    then: {M: 0.3, L: 0.7, VL: 0.0}
  - if: {slip: Z, force: S, acceleration: Z}
    then: {M: 0.4, L: 0.6, VL: 0.0}
  - if: {slip: Z, force: S, acceleration: S}
    then: {M: 0.3, L: 0.7, VL: 0.0}
  - if: {slip: Z, force: S, acceleration: L}
    then: {M: 0.3, L: 0.5, VL: 0.2}
  - if: {slip: Z, force: M, acceleration: NL}
    then: {NVS: 0.3, Z: 0.7}
  - if: {slip: Z, force: M, acceleration: NS}
    then: {NVS: 0.4, Z: 0.6}
  - if: {slip: Z, force: M, acceleration: Z}
    then: {NVS: 0.4, Z: 0.6}
  - if: {slip: Z, force: M, acceleration: S}
    then: {NVS: 0.3, Z: 0.7}
  - if: {slip: Z, force: M, acceleration: L}
    then: {NVS: 0.1, Z: 0.9}
  - if: {slip: Z, force: L, acceleration: NL}
    then: {NVS: 0.7, Z: 0.3}
  - if: {slip: Z, force: L, acceleration: NS}
    then: {NVS: 0.8, Z: 0.2}
  - if: {slip: Z, force: L, acceleration: Z}
    then: {NVS: 0.8, Z: 0.2}
  - if: {slip: Z, force: L, acceleration: S}
    then: {NVS: 0.7, Z: 0.3}
  - if: {slip: Z, force: L, acceleration: L}
    then: {NVS: 0.5, Z: 0.5}
  - if: {slip: VS, force: Z, acceleration: NL}
    then: {L: 0.1, VL: 0.9}
  - if: {slip: VS, force: Z, acceleration: NS}
    then: {L: 0.2, VL: 0.8}
  - if: {slip: VS, force: Z, acceleration: Z}
    then: {L: 0.2, VL: 0.8}
  - if: {slip: VS, force: Z, acceleration: S}
    then: {L: 0.15, VL: 0.85}
  - if: {slip: VS, force: Z, acceleration: L}
    then: {L: 0.1, VL: 0.9}
  - if: {slip: VS, force: S, acceleration: NL}
    then: {S: 0.1, M: 0.4, L: 0.5}
  - if: {slip: VS, force: S, acceleration: NS}
    then: {S: 0.2, M: 0.4, L: 0.4}
  - if: {slip: VS, force: S, acceleration: Z}
    then: {S: 0.25, M: 0.5, L: 0.25}
  - if: {slip: VS, force: S, acceleration: S}
    then: {S: 0.1, M: 0.5, L: 0.4}
  - if: {slip: VS, force: S, acceleration: L}
    then: {S: 0.0, M: 0.4, L: 0.6}
  - if: {slip: VS, force: M, acceleration: NL}
    then: {Z: 0.1, VS: 0.8, S: 0.1}
  - if: {slip: VS, force: M, acceleration: NS}
    then: {Z: 0.2, VS: 0.7, S: 0.1}
  - if: {slip: VS, force: M, acceleration: Z}
    then: {Z: 0.3, VS: 0.6, S: 0.1}
  - if: {slip: VS, force: M, acceleration: S}
    then: {Z: 0.2, VS: 0.7, S: 0.1}
  - if: {slip: VS, force: M, acceleration: L}
    then: {Z: 0.1, VS: 0.7, S: 0.2}
  - if: {slip: VS, force: L, acceleration: NL}
    then: {Z: 0.6, VS: 0.3, S: 0.1}
  - if: {slip: VS, force: L, acceleration: NS}
    then: {Z: 0.8, VS: 0.1, S: 0.1}
  - if: {slip: VS, force: L, acceleration: Z}
    then: {Z: 0.8, VS: 0.2, S: 0.0}
  - if: {slip: VS, force: L, acceleration: S}
    then: {Z: 0.6, VS: 0.4, S: 0.0}
  - if: {slip: VS, force: L, acceleration: L}
    then: {Z: 0.5, VS: 0.4, S: 0.1}
  - if: {slip: S, force: Z, acceleration: NL}
    then: {M: 0.1, L: 0.6, VL: 0.3}
  - if: {slip: S, force: Z, acceleration: NS}
    then: {M: 0.1, L: 0.7, VL: 0.2}
  - if: {slip: S, force: Z, acceleration: Z}
    then: {M: 0.2, L: 0.6, VL: 0.2}
  - if: {slip: S, force: Z, acceleration: S}
    then: {M: 0.1, L: 0.7, VL: 0.2}
  - if: {slip: S, force: Z, acceleration: L}
    then: {M: 0.0, L: 0.7, VL: 0.3}
  - if: {slip: S, force: S, acceleration: NL}
    then: {M: 0.1, L: 0.8, VL: 0.1}
  - if: {slip: S, force: S, acceleration: NS}
    then: {M: 0.2, L: 0.7, VL: 0.0}
  - if: {slip: S, force: S, acceleration: Z}
    then: {M: 0.3, L: 0.7, VL: 0.0}
  - if: {slip: S, force: S, acceleration: S}
    then: {M: 0.3, L: 0.6, VL: 0.1}
  - if: {slip: S, force: S, acceleration: L}
    then: {M: 0.1, L: 0.7, VL: 0.2}
  - if: {slip: S, force: M, acceleration: NL}
    then: {S: 0.2, M: 0.8, L: 0.0}
  - if: {slip: S, force: M, acceleration: NS}
    then: {S: 0.3, M: 0.7, L: 0.0}
  - if: {slip: S, force: M, acceleration: Z}
    then: {S: 0.4, M: 0.6, L: 0.0}
  - if: {slip: S, force: M, acceleration: S}
    then: {S: 0.2, M: 0.8, L: 0.0}
  - if: {slip: S, force: M, acceleration: L}
    then: {S: 0.1, M: 0.7, L: 0.2}
  - if: {slip: S, force: L, acceleration: NL}
    then: {VS: 0.3, S: 0.6, M: 0.1}
  - if: {slip: S, force: L, acceleration: NS}
    then: {VS: 0.4, S: 0.6, M: 0.0}
  - if: {slip: S, force: L, acceleration: Z}
    then: {VS: 0.5, S: 0.5, M: 0.0}
  - if: {slip: S, force: L, acceleration: S}
    then: {VS: 0.4, S: 0.5, M: 0.1}
  - if: {slip: S, force: L, acceleration: L}
    then: {VS: 0.2, S: 0.7, M: 0.1}
  - if: {slip: M, force: Z, acceleration: NL}
    then: {L: 0.0, VL: 0.8, VVL: 0.2}
  - if: {slip: M, force: Z, acceleration: NS}
    then: {L: 0.1, VL: 0.75, VVL: 0.15}
  - if: {slip: M, force: Z, acceleration: Z}
    then: {L: 0.1, VL: 0.8, VVL: 0.1}
  - if: {slip: M, force: Z, acceleration: S}
    then: {L: 0.0, VL: 0.9, VVL: 0.1}
  - if: {slip: M, force: Z, acceleration: L}
    then: {L: 0.0, VL: 0.7, VVL: 0.3}
  - if: {slip: M, force: S, acceleration: NL}
    then: {L: 0.1, VL: 0.9, VVL: 0.0}
  - if: {slip: M, force: S, acceleration: NS}
    then: {L: 0.2, VL: 0.8, VVL: 0.0}
  - if: {slip: M, force: S, acceleration: Z}
    then: {L: 0.3, VL: 0.7, VVL: 0.0}
  - if: {slip: M, force: S, acceleration: S}
    then: {L: 0.1, VL: 0.9, VVL: 0.0}
  - if: {slip: M, force: S, acceleration: L}
    then: {L: 0.0, VL: 0.9, VVL: 0.1}
  - if: {slip: M, force: M, acceleration: NL}
    then: {M: 0.1, L: 0.8, VL: 0.1}
  - if: {slip: M, force: M, acceleration: NS}
    then: {M: 0.2, L: 0.7, VL: 0.1}
  - if: {slip: M, force: M, acceleration: Z}
    then: {M: 0.3, L: 0.6, VL: 0.1}
  - if: {slip: M, force: M, acceleration: S}
    then: {M: 0.2, L: 0.7, VL: 0.1}
  - if: {slip: M, force: M, acceleration: L}
    then: {M: 0.1, L: 0.7, VL: 0.2}
  - if: {slip: M, force: L, acceleration: NL}
    then: {S: 0.3, M: 0.6, L: 0.1}
  - if: {slip: M, force: L, acceleration: NS}
    then: {S: 0.3, M: 0.7, L: 0.0}
  - if: {slip: M, force: L, acceleration: Z}
    then: {S: 0.4, M: 0.6, L: 0.0}
  - if: {slip: M, force: L, acceleration: S}
    then: {S: 0.3, M: 0.6, L: 0.1}
  - if: {slip: M, force: L, acceleration: L}
    then: {S: 0.1, M: 0.7, L: 0.2}
  - if: {slip: L, force: Z, acceleration: NL}
    then: {VL: 0.15, VVL: 0.85}
  - if: {slip: L, force: Z, acceleration: NS}
    then: {VL: 0.2, VVL: 0.8}
  - if: {slip: L, force: Z, acceleration: Z}
    then: {VL: 0.2, VVL: 0.8}
  - if: {slip: L, force: Z, acceleration: S}
    then: {VL: 0.2, VVL: 0.8}
  - if: {slip: L, force: Z, acceleration: L}
    then: {VL: 0.1, VVL: 0.9}
  - if: {slip: L, force: S, acceleration: NL}
    then: {L: 0.0, VL: 0.8, VVL: 0.2}
  - if: {slip: L, force: S, acceleration: NS}
    then: {L: 0.0, VL: 0.9, VVL: 0.1}
  - if: {slip: L, force: S, acceleration: Z}
    then: {L: 0.1, VL: 0.9, VVL: 0.0}
  - if: {slip: L, force: S, acceleration: S}
    then: {L: 0.0, VL: 0.8, VVL: 0.2}
  - if: {slip: L, force: S, acceleration: L}
    then: {L: 0.0, VL: 0.6, VVL: 0.4}
  - if: {slip: L, force: M, acceleration: NL}
    then: {M: 0.0, L: 0.9, VL: 0.1}
  - if: {slip: L, force: M, acceleration: NS}
    then: {M: 0.0, L: 0.8, VL: 0.2}
  - if: {slip: L, force: M, acceleration: Z}
    then: {M: 0.0, L: 0.7, VL: 0.3}
  - if: {slip: L, force: M, acceleration: S}
    then: {M: 0.0, L: 0.9, VL: 0.1}
  - if: {slip: L, force: M, acceleration: L}
    then: {M: 0.2, L: 0.8, VL: 0.0}
  - if: {slip: L, force: L, acceleration: NL}
    then: {M: 0.3, L: 0.7}
  - if: {slip: L, force: L, acceleration: NS}
    then: {M: 0.5, L: 0.5}
  - if: {slip: L, force: L, acceleration: Z}
    then: {M: 0.8, L: 0.2}
  - if: {slip: L, force: L, acceleration: S}
    then: {M: 0.4, L: 0.6}
  - if: {slip: L, force: L, acceleration: L}
    then: {M: 0.2, L: 0.8}
