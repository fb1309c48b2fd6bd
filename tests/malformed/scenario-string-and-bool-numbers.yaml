# what is wrong: a quoted mass and a boolean seed (were coerced silently)
# expect: object.mass_kg | 6 | valid number
# expect: seed | 7 | valid integer
kind: scenario
name: coerced
object: {mass_kg: "0.125"}
seed: true
