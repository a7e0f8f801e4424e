# `make run`: design a seed that falls slowly (paper Sec. 9.1's task in its steady form: the
# height lost per second over the last 30 % of the flight, lower is better) from three
# natural seeds of ../shared/seeds/natural5000: seed00 (Bluebird Vine, Petrea volubilis, a
# five-lobed calyx that falls turning), seed40 (Congea tomentosa) and seed60, the three
# seeds the paper study's Sec. 9.1 design is made of (docs/results.md: 0.96 seed00 + 0.59
# seed40 + 0.35 seed60 fell 33 % less than the best base). Under samara's masses that blend
# ends this flight falling at 1.06 m/s against seed00's 1.52 (docs/results/make-run/): the
# space holds a seed that falls slower because its wing is larger on the same 0.5 g.
# Why this flight: a seed released from rest first falls freely, then settles into its
# terminal descent within a few v_t/g (0.1–0.16 s at 1.0–1.5 m/s). The tail of a 0.4 s
# flight starts at 0.28 s, past that: the loss reads the settled fall, not the free fall of
# the first tenths of a second, and the slower a seed falls the sooner it settles.
# Arbitrary weights (each in [0, 1], their sum at most 2, as in the paper) started at
# seed00 alone, ZeroGrads-expectation with the paper's σ schedule, each release with its
# Euler angles uniform in ±0.005 rad (the task's p(α)). The default flight configuration
# (41³ cells of 5 mm, dt = 0.1 ms) for 4000 steps, 5 iterations of the centre and three
# probes, and `samara study paper descent --reflights 6`: every design re-flown under the
# same 6 fresh α, then compared launch by launch.
# Two natural seeds alone (seed00 and seed10, Hopea hainanensis) do not make this task: every
# blend of seed10 into seed00 falls faster than seed00, which sits in the corner of that space.
name: run
kind: descent
library: natural5000
bases: [seed00, seed40, seed60]
mode: arbitrary
initial_weights: {seed00: 1, seed40: 0, seed60: 0}
loss_form: steady
simulation:
  steps: 4000
optimizer:
  kind: zerograds
  iterations: 5
  probes: 3
  sigma: 0.15
  sigma_decay: 0.99
