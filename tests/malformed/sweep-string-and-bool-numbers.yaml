# what is wrong: a boolean and a quoted value, a quoted from, a quoted seed and a boolean seeds (ran: true was 1 kg)
# expect: parameters[0].values[0] | 11 | valid number (got True)
# expect: parameters[0].values[1] | 11 | valid number (got '0.1')
# expect: parameters[1].values.from | 13 | valid number (got '0.5')
# expect: seed | 14 | valid integer (got '3')
# expect: seeds | 15 | valid integer (got True)
kind: sweep
name: loose
controllers: [table-5.1-supervised]
parameters:
  - {path: object.mass_kg, values: [true, '0.1']}
  - path: object.mu_kinetic
    values: {from: '0.5', to: 0.6, steps: 2}
seed: '3'
seeds: true
metrics: [held]
