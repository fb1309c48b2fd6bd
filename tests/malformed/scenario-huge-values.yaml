# what is wrong: duration 1e308 s and mass 1e308 kg validated, then crashed simulate
# expect: duration_s | 6 | less than or equal to 600
# expect: object.mass_kg | 7 | less than or equal to 10
kind: scenario
name: huge
duration_s: 1e308
object: {mass_kg: 1e308}
