kind: rulebase
name: table-5.5
source: "Table 5.5: reinforcement learning, hierarchical neurofuzzy subnetwork B"
description: "Subnetwork B of the hierarchical controller: end effector vertical acceleration -> percentage increase in motor voltage. Each printed column is one rule; all four output confidences are listed, zeros included."
inputs:
  - {name: acceleration, unit: m/s^2, range: [-20, 20], sets: [NL, NM, NS, Z, S, M, L]}
output:
  name: increase
  unit: "%"
  sets: {Z: 0, S: 10, M: 25, L: 50}
rules:
  - if: {acceleration: NL}
    then: {Z: 0.0, S: 0.0, M: 0.2, L: 0.8}
  - if: {acceleration: NM}
    then: {Z: 0.05, S: 0.25, M: 0.6, L: 0.1}
  - if: {acceleration: NS}
    then: {Z: 0.2, S: 0.7, M: 0.1, L: 0.0}
  - if: {acceleration: Z}
    then: {Z: 0.95, S: 0.05, M: 0.0, L: 0.0}
  - if: {acceleration: S}
    then: {Z: 0.1, S: 0.8, M: 0.1, L: 0.0}
  - if: {acceleration: M}
    then: {Z: 0.0, S: 0.25, M: 0.6, L: 0.15}
  - if: {acceleration: L}
    then: {Z: 0.0, S: 0.0, M: 0.1, L: 0.9}
