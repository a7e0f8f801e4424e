# `make run` where ../shared/seeds is absent: examples/run.yaml on the built-in library's two
# single-winged shapes (a maple-like wing and a ribbon) instead of the natural samaras; the
# same task, flight, budget and evaluation (see that file).
name: run-builtin
kind: spin
library: builtin
bases: [single_wing, ribbon]
mode: arbitrary
simulation:
  steps: 2000
optimizer:
  kind: zerograds
  iterations: 5
  probes: 3
  sigma: 0.15
  sigma_decay: 0.99
