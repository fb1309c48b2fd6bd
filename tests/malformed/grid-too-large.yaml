# what is wrong: 12 inputs of 5 sets: 5^12 antecedents (ran out of memory); the grid limit is 100,000
# expect: inputs | 5 | 244,140,625 antecedents (5 x 5 x 5 x 5 x 5 x 5 x 5 x 5 x 5 x 5 x 5 x 5 sets) x 2 output sets = 488,281,250 possible rules, above the limit of 100,000
kind: rulebase
name: grid
inputs:
  - {name: x1, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x2, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x3, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x4, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x5, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x6, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x7, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x8, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x9, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x10, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x11, range: [0, 1], sets: [A, B, C, D, E]}
  - {name: x12, range: [0, 1], sets: [A, B, C, D, E]}
output: {name: v, sets: {Z: 0, L: 1}}
