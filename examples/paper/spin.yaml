# Paper Sec. 9.2 at the paper's settings: the fastest spin about the vertical (loss −|ω_z| at
# the end of an 8000-step flight, 0.8 s), eight natural bases, barycentric weights started at
# seed30, ZeroGrads-expectation with 50 iterations of the centre and five probes (σ 0.15,
# ×0.99 an iteration), each release with its Euler angles uniform in ±0.005 rad.
# 300 flights on 41³: run it on a worker pool (`samara serve` + `samara worker`).
name: paper-spin
kind: spin
library: natural5000
bases: [seed00, seed10, seed20, seed30, seed40, seed50, seed60, seed70]
mode: barycentric
initial_weights: {seed00: 0, seed10: 0, seed20: 0, seed30: 1, seed40: 0, seed50: 0, seed60: 0, seed70: 0}
simulation:
  steps: 8000
optimizer:
  kind: zerograds
  iterations: 50
  probes: 5
  sigma: 0.15
  sigma_decay: 0.99
