# Paper Sec. 9.1 at the public code's settings: fall as slowly as possible (loss −z of the
# centre of mass at the end of an 8000-step flight, 0.8 s), eight natural bases, arbitrary
# weights (each in [0, 1], sum ≤ 2) started at seed00 alone, ZeroGrads-expectation with 100
# iterations of the centre and five probes (σ 0.15, ×0.99 an iteration), each release with
# its Euler angles uniform in ±0.005 rad (the task's default p(α)).
# 600 flights on 41³: run it on a worker pool (`samara study paper descent --api URL`).
name: paper-descent
kind: descent
library: natural5000
bases: [seed00, seed10, seed20, seed30, seed40, seed50, seed60, seed70]
mode: arbitrary
initial_weights: {seed00: 1, seed10: 0, seed20: 0, seed30: 0, seed40: 0, seed50: 0, seed60: 0, seed70: 0}
simulation:
  steps: 8000
optimizer:
  kind: zerograds
  iterations: 100
  probes: 5
  sigma: 0.15
  sigma_decay: 0.99
