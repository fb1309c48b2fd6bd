# what is wrong: probabilities given as a boolean and a quoted number (validated)
# expect: arcs[0].probability | 8 | valid number (got True)
# expect: arcs[1].probability | 9 | valid number (got '0.15')
kind: mdp
name: loose
parameters: {alpha: 0.85, beta: 0.12}
arcs:
  - {from: not_touching, action: grip, to: OK, probability: true, reward: 10}
  - {from: not_touching, action: grip, to: not_touching, probability: '0.15', reward: -1}
