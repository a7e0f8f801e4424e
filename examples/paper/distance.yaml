# Paper Sec. 9.3 at the public code's settings: thrown at 10 m/s along +x, fly far and high
# with little drift (loss −x − z + |y| at the end). Eleven natural bases (seed00 … seed100,
# the first specimen of species 0–10), arbitrary weights with their sum capped at 3, started
# at 0.2 on every base; ZeroGrads-expectation with 100 iterations of the centre and seven
# probes (σ 0.10, ×0.99 an iteration).
# The flight as the public code flies it: dt = 0.02 ms, 40,000 steps (0.8 s), the seed at
# 2.5 cells per template unit (its other experiments use 3); the throw's 10 m/s is its 0.04
# lattice units at dx = 5 mm.
# p(α): each Euler angle uniform in ±0.3 rad, the spread of the public code's commented
# setting (σ₁ = 0.6; its active line sets σ₁ = 0, a fixed pose); the paper's text says ±0.6.
# Not expressed here: the public code also caps each weight at 0.5; samara's arbitrary space
# caps each at 1.
# 800 flights of 40,000 steps: run it on a worker pool.
name: paper-distance
kind: distance
library: natural5000
bases: [seed00, seed10, seed20, seed30, seed40, seed50, seed60, seed70, seed80, seed90, seed100]
mode: arbitrary
weight_sum_max: 3
initial_weights:
  {seed00: 0.2, seed10: 0.2, seed20: 0.2, seed30: 0.2, seed40: 0.2, seed50: 0.2, seed60: 0.2,
   seed70: 0.2, seed80: 0.2, seed90: 0.2, seed100: 0.2}
alpha:
  euler: {low: [-0.3, -0.3, -0.3], high: [0.3, 0.3, 0.3]}
  velocity: {low: [10.0, 0.0, 0.0], high: [10.0, 0.0, 0.0]}
simulation:
  dt: 2.0e-5
  steps: 40000
  cells_per_unit: 2.5
  record_every: 400
optimizer:
  kind: zerograds
  iterations: 100
  probes: 7
  sigma: 0.10
  sigma_decay: 0.99
