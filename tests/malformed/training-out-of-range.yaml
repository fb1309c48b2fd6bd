# what is wrong: eta is inf, target_mse is 1e308 ("converged after 0 epochs"), max_epochs is a float
# expect: supervised.eta | 8 | finite number
# expect: supervised.target_mse | 9 | less than or equal to 100
# expect: supervised.max_epochs | 10 | valid integer
kind: training
name: t
supervised:
  eta: .inf
  target_mse: 1e308
  max_epochs: 10.0
