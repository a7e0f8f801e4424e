# `make run` where ../shared/seeds is absent: examples/run.yaml's task (see that file: the
# steady descent over the last 30 % of a 0.4 s flight, the same budget and evaluation) on the
# built-in library's two dipterocarp-like shapes, five_wings and three_wings (pitched blades
# around a hub), the built-in analogues of the natural seeds that fall turning; started at
# five_wings alone.
name: run-builtin
kind: descent
library: builtin
bases: [five_wings, three_wings]
mode: arbitrary
initial_weights: {five_wings: 1, three_wings: 0}
loss_form: steady
simulation:
  steps: 4000
optimizer:
  kind: zerograds
  iterations: 5
  probes: 3
  sigma: 0.15
  sigma_decay: 0.99
