kind: rulebase
name: my-rulebase
source: "a 3 x 3 grip controller written for the tutorial"
description: >-
  Close fast with no contact, hold a moderate force, squeeze harder on slip, ease off when the force is
  high. Three sets per input instead of the chapter's five and four.
inputs:
  - {name: slip, unit: mm/s, range: [0, 80], sets: [Z, S, L]}        # evenly spaced triangles
  - {name: force, unit: mN, range: [0, 2500], sets: [Z, M, L]}
output:
  name: voltage
  unit: V
  sets: {NVS: -0.75, Z: 0.0, S: 1.5, M: 2.7, VVL: 5.0}               # centres, V
rules:
  - if: {slip: Z, force: Z}
    then: {M: 0.2, VVL: 0.8}          # no contact yet: close
  - if: {slip: Z, force: M}
    then: {Z: 0.7, S: 0.3}            # holding: keep the grip
  - if: {slip: Z, force: L}
    then: {NVS: 0.8, Z: 0.2}          # too hard: ease off
  - if: {slip: S, force: Z}
    then: {VVL: 1.0}
  - if: {slip: S, force: M}
    then: {S: 0.4, M: 0.6}            # slipping a little: squeeze
  - if: {slip: S, force: L}
    then: {Z: 0.5, S: 0.5}
  - if: {slip: L, force: Z}
    then: {VVL: 1.0}
  - if: {slip: L, force: M}
    then: {M: 0.3, VVL: 0.7}          # slipping fast: squeeze hard
  - if: {slip: L, force: L}
    then: {S: 0.6, M: 0.4}
