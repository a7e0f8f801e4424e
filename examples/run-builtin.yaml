# `make run` where ../shared/seeds is absent: examples/run.yaml's task (see that file: the
# steady descent over the last 30 % of a 0.7 s flight, the same step sizes and evaluation) on
# the built-in library's two dipterocarp-like shapes, five_wings and three_wings (pitched
# blades around a hub), the built-in analogues of the natural seeds that fall turning: both
# spin at 6-9 rad/s by the tail. Alone they fall at 2.1-2.2 m/s; the space holds slower
# fallers, blends whose weights sum towards the cap of 2 (a larger rotor on the same 0.5 g).
# They fall faster than the natural seeds and settle later (v_t/g = 0.22-0.23 s), yet over
# the tail, from 0.49 s, they fall at 98-99 % of their descent over the last 30 % of a 1 s
# flight (docs/results.md, "`make run`").
# The same budget as examples/run.yaml (see there why): 3 iterations of the centre
# and two probes (three flights an iteration, the fewest that fit a gradient of 2 weights),
# then 3 fresh launches of both bases and the optimised design (the start is five_wings
# alone): 18 flights of 7000 steps. Started at five_wings alone, the better base.
name: run-builtin
kind: descent
library: builtin
bases: [five_wings, three_wings]
mode: arbitrary
initial_weights: {five_wings: 1, three_wings: 0}
loss_form: steady
simulation:
  steps: 7000
optimizer:
  kind: zerograds
  iterations: 3
  probes: 2
  sigma: 0.15
  sigma_decay: 0.99
  weight_lr: 0.15
