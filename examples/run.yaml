# `make run`: design a seed that falls slowly (paper Sec. 9.1's task in its steady form: the
# descent speed over the last 30 % of the flight, lower is better) from two natural seeds of
# ../shared/seeds/natural5000 that fall turning: seed00 (Bluebird Vine, Petrea volubilis: a
# five-lobed calyx) and seed10 (Hopea hainanensis, a winged dipterocarp), the two that fell
# least in the paper study's Sec. 9.1 (docs/results.md) and fly its 0.8 s without diverging
# under either mass model.
# Why this task: a seed released from rest first falls freely and then settles into its
# terminal descent; with the default 0.5 g (30 % in the nut) these seeds reach about
# 1.5 m/s, so v_t/g ≈ 0.16 s, and after 0.28 s (the start of the tail of a 0.4 s flight)
# they fall within about 10 % of their terminal speed: the loss reads the steady fall, not
# the free fall of the first tenths of a second. The optimiser may grow the seed (arbitrary
# weights, each in [0, 1], their sum at most 2 as in the paper): a larger wing on the same
# mass falls slower, the physics the paper's Sec. 9.1 design found.
# Started at seed00 alone, the slower faller of the two under samara's masses; ZeroGrads-
# expectation with the paper's σ schedule, each release with its Euler angles uniform in
# ±0.005 rad (the task's p(α)). The default flight configuration (41³ cells of 5 mm,
# dt = 0.1 ms) for 4000 steps (0.4 s), 5 iterations of the centre and three probes, so that
# the design and its evaluation (`samara study paper descent --reflights 6`: every design
# re-flown under the same 6 fresh α, then the paired comparison) fit in 10 minutes on 2 cores.
name: run
kind: descent
library: natural5000
bases: [seed00, seed10]
mode: arbitrary
initial_weights: {seed00: 1, seed10: 0}
loss_form: steady
simulation:
  steps: 4000
optimizer:
  kind: zerograds
  iterations: 5
  probes: 3
  sigma: 0.15
  sigma_decay: 0.99
