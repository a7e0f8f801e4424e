# Paper Sec. 9.4 at the public code's settings (its regression script): come back (loss: the
# distance from the start's vertical axis at the end minus that halfway). Eight natural
# bases, arbitrary weights with their sum capped at 4, started at the script's vector;
# ZeroGrads with 100 iterations of the centre and ten probes (σ 0.15, ×0.995 an iteration),
# one step on the weights per iteration. α is fixed: the evaluation flies each design once,
# since every re-flight would be the same flight.
# The launch is examples/boomerang.yaml's: upright (Euler (π/2, 0, 0)) at (5, 0, 2.5) m/s,
# spinning about +y with 4.03e-5 kg·m²/s (1e3 lattice units at dx = 5 mm, dt = 1e-4 s), for
# 0.8 s, at the halved time step (dt = 5e-5 s, 16,000 steps) that keeps the spinning tips
# under samara's Mach limit (see that file).
# Not expressed here: the script draws a fresh surrogate network every iteration; samara's
# ZeroGrads keeps training one.
name: paper-boomerang
kind: boomerang
library: natural5000
bases: [seed00, seed10, seed20, seed30, seed40, seed50, seed60, seed70]
mode: arbitrary
weight_sum_max: 4
initial_weights:
  {seed00: 0.0491, seed10: 0.3766, seed20: 0.3517, seed30: 0.3290, seed40: 0.4185,
   seed50: 0.3372, seed60: 0.4427, seed70: 0.3568}
alpha:
  euler: {low: [1.5707963267948966, 0.0, 0.0], high: [1.5707963267948966, 0.0, 0.0]}
  velocity: {low: [5.0, 0.0, 2.5], high: [5.0, 0.0, 2.5]}
  angular_momentum: {low: [0.0, 4.03125e-5, 0.0], high: [0.0, 4.03125e-5, 0.0]}
simulation:
  dt: 5.0e-5
  steps: 16000
  record_every: 200
optimizer:
  kind: zerograds
  iterations: 100
  probes: 10
  sigma: 0.15
  sigma_decay: 0.995
  weight_steps: 1
