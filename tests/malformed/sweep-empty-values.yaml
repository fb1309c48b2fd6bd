# what is wrong: a parameter with no values
# expect: parameters[1].values | 10 | no values
kind: sweep
name: empty
controllers: [table-5.1-supervised]
parameters:
  - path: object.mass_kg
    values: [0.1, 0.2]
  - path: object.mu_static
    values: []
metrics: [held]
