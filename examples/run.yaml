# `make run`: design a seed that falls slowly (paper Sec. 9.1's task in its steady form: the
# height lost per second over the last 30 % of the flight, lower is better) from two natural
# seeds of ../shared/seeds/natural5000: seed00 (Bluebird Vine, Petrea volubilis, a
# five-lobed calyx that falls steadily, the slowest of the paper study's Sec. 9.1 bases) and
# seed60 (which autorotates, 12 rad/s), two of the three seeds the paper study's Sec. 9.1
# design is made of (docs/results.md): the space holds seeds that fall slower than either,
# blends whose weights sum towards the cap of 2 (a larger wing on the same 0.5 g). The loss
# reads the steady descent: the tail's mean rate of fall, not the height at one instant.
#
# Why this flight: a seed released from rest falls freely, then settles into its terminal
# descent over a few settling times v_t/g (0.17-0.18 s for these seeds), and the faster it
# falls the later it settles. 7000 steps are 0.7 s (the paper's public code flies 0.8 s):
# the tail the loss reads starts at 0.49 s, and over it the bases fall at 97.6-99.3 % of
# their descent over the last 30 % of a 1 s flight, seed60 spinning at 12 rad/s
# (docs/results.md, "`make run`"). The tail of a 0.4 s flight starts at 0.28 s, under two
# settling times: it would score how fast a seed gathers speed as much as its fall.
#
# Why this budget: `make run` is meant to end within 10 minutes on 2 cores, so it flies 18
# flights of 7000 steps (docs/results.md, "`make run`", the time they took): 3 iterations of
# the centre and two probes (three flights an iteration, the fewest that fit a gradient of 2
# weights), then 3 fresh launches (the Makefile's RUN_REFLIGHTS) of each base and the
# optimised design (the start is seed00 alone, so its flights are seed00's). A third base
# (seed40) would add a probe to every iteration and a design to the evaluation, 25 flights;
# a shorter flight would read the release. Started at seed00 alone, the best base, so the gain is over the best base,
# not over a poor start. The paper's ZeroGrads moves each weight by at most 0.03 an
# iteration (3 Adam steps of 0.01), a reach of 3 over its 100 iterations; in 3 iterations
# that step would keep the centre within 0.09 of seed00. The design lies at the cap, the
# second weight about 1 from the start: steps of 0.15 (at most 0.45 an iteration, three
# times the probes' σ) reach 1.35 in the 3 iterations. Steps of 0.1 reach 0.9, so the
# centre stopped short of it, still descending, and the gain hung on the last digits of
# the arithmetic: −15.6 % on an AVX2 machine, −14.1 % on an AVX-512 one (docs/results.md).
# Each release has its Euler angles uniform in ±0.005 rad (the task's p(α)); the default
# flight configuration (41³ cells of 5 mm, dt = 0.1 ms, shell masses of 0.5 g).
name: run
kind: descent
library: natural5000
bases: [seed00, seed60]
mode: arbitrary
initial_weights: {seed00: 1, seed60: 0}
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
