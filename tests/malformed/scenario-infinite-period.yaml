# what is wrong: control_period_s is .inf (used to crash validate with OverflowError)
# expect: control_period_s | 5 | finite number
kind: scenario
name: inf-period
control_period_s: .inf
