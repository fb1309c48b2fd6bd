kind: rulebase
name: table-5.6
source: "Table 5.6: reinforcement learning, neurofuzzy controller (2), acceleration limiter"
description: "Neurofuzzy controller (2) of Figure 5.21 (fingertip force, applied motor voltage -> maximum absolute end effector acceleration |a_max|). The voltage sets are triangles peaking at the output-voltage centres; the table's corner label reads max-min."
inputs:
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, S, M, L]}
  - {name: voltage, unit: V, range: [-5, 5], sets: [{name: NVS, points: [-5, -0.75, 0.0]}, {name: Z, points: [-0.75, 0.0, 0.75]}, {name: VS, points: [0.0, 0.75, 1.5]}, {name: S, points: [0.75, 1.5, 2.7]}, {name: M, points: [1.5, 2.7, 3.9]}, {name: L, points: [2.7, 3.9, 4.45]}, {name: VL, points: [3.9, 4.45, 5.0]}, {name: VVL, points: [4.45, 5.0, 5.0]}]}
output:
  name: a_max
  unit: m/s^2
  sets: {Z: 0, S: 5, M: 10, L: 15}
rules:
  - if: {force: Z, voltage: NVS}
    then: {Z: 1.0}
  - if: {force: Z, voltage: Z}
    then: {Z: 0.9, S: 0.1}
  - if: {force: Z, voltage: VS}
    then: {Z: 0.85, S: 0.15}
  - if: {force: Z, voltage: S}
    then: {Z: 0.8, S: 0.2}
  - if: {force: Z, voltage: M}
    then: {Z: 0.7, S: 0.3}
  - if: {force: Z, voltage: L}
    then: {Z: 0.6, S: 0.4}
  - if: {force: Z, voltage: VL}
    then: {Z: 0.6, S: 0.4}
  - if: {force: Z, voltage: VVL}
    then: {Z: 0.7, S: 0.3}
  - if: {force: S, voltage: NVS}
    then: {L: 0.9, M: 0.1}
  - if: {force: S, voltage: Z}
    then: {L: 0.9, M: 0.1}
  - if: {force: S, voltage: VS}
    then: {L: 0.85, M: 0.15}
  - if: {force: S, voltage: S}
    then: {L: 0.8, M: 0.2}
  - if: {force: S, voltage: M}
    then: {L: 0.8, M: 0.2}
  - if: {force: S, voltage: L}
    then: {L: 0.7, M: 0.3}
  - if: {force: S, voltage: VL}
    then: {L: 0.5, M: 0.5}
  - if: {force: S, voltage: VVL}
    then: {L: 0.4, M: 0.6}
  - if: {force: M, voltage: NVS}
    then: {L: 0.6, M: 0.4}
  - if: {force: M, voltage: Z}
    then: {L: 0.5, M: 0.5}
  - if: {force: M, voltage: VS}
    then: {L: 0.4, M: 0.5, S: 0.1}
  - if: {force: M, voltage: S}
    then: {L: 0.2, M: 0.6, S: 0.2}
  - if: {force: M, voltage: M}
    then: {L: 0.1, M: 0.6, S: 0.3}
  - if: {force: M, voltage: L}
    then: {M: 0.5, S: 0.5}
  - if: {force: M, voltage: VL}
    then: {M: 0.1, S: 0.8, Z: 0.1}
  - if: {force: M, voltage: VVL}
    then: {S: 0.6, Z: 0.4}
  - if: {force: L, voltage: NVS}
    then: {Z: 0.2, S: 0.8}
  - if: {force: L, voltage: Z}
    then: {Z: 0.4, S: 0.6}
  - if: {force: L, voltage: VS}
    then: {Z: 0.6, S: 0.4}
  - if: {force: L, voltage: S}
    then: {Z: 0.7, S: 0.3}
  - if: {force: L, voltage: M}
    then: {Z: 0.8, S: 0.2}
  - if: {force: L, voltage: L}
    then: {Z: 0.8, S: 0.2}
  - if: {force: L, voltage: VL}
    then: {Z: 0.95, S: 0.05}
  - if: {force: L, voltage: VVL}
    then: {Z: 1.0}
