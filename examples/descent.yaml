# Paper Sec. 9.1 — descent: fall as little as possible in 1 s (loss −z of the centre of
# mass at the end). Eight natural bases (the first specimen of species 0–7), barycentric
# weights, ZeroGrads-expectation with the public code's defaults: 100 iterations of five
# probes and the centre, each release with its Euler angles uniform in ±0.005 rad.
# 600 flights of 10,000 steps on 41³: run it on a worker pool (`samara serve` +
# `samara worker`), or try descent-quick.yaml first.
name: descent
kind: descent
library: natural5000
bases: [seed00, seed10, seed20, seed30, seed40, seed50, seed60, seed70]
mode: barycentric
optimizer:
  kind: zerograds
  iterations: 100
  probes: 5
  sigma: 0.15
  sigma_decay: 0.99
