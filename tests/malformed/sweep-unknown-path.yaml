# what is wrong: a parameter path the scenario does not have (object.weight_kg), and a group (gripper)
# expect: parameters[0].path | 8 | unknown field 'weight_kg' in object
# expect: parameters[1].path | 10 | gripper is a group of fields
kind: sweep
name: bad-path
controllers: [table-5.1-supervised]
parameters:
  - path: object.weight_kg
    values: [0.1, 0.2]
  - path: gripper
    values: [1, 2]
metrics: [held]
