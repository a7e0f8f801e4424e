# Paper Sec. 9.4 — boomerang, launched as the paper's public code launches it: upright
# (Euler angles (π/2, 0, 0): the span vertical, the seed's plane the x–z plane) at
# (5, 0, 2.5) m/s (0.1, 0, 0.05 lattice units), spinning about +y, the plane's normal, with
# 4.03e-5 kg·m²/s (1e3 lattice units at dx = 5 mm, dt = 1e-4 s), for 0.8 s. Loss: the
# distance from the start's vertical axis at the end minus that halfway (the public code's
# step 8000 minus step 4000). (The paper's text says (5, 0, 10) m/s, 10,000 steps and the
# distance at the end.)
# The time step is halved, dt = 5e-5 s (16,000 steps for the same 0.8 s, p(α) therefore
# written out in SI): at dt = 1e-4 s the spinning tips of the eight bases start at Mach
# 0.40–1.24 (area-spread shell masses) and those of the start at 0.55, past samara's Mach
# limit of 0.4 (the public code has none); at 5e-5 s the start is at Mach 0.28. A design
# whose tips still pass the limit (seed20 alone: 0.62) is refused as infeasible, as one that
# diverges. The launch Mach numbers: docs/data/boomerang/tip_mach.json, from
#   PYTHONPATH=. .venv/bin/python docs/data/boomerang/tip_mach.py > docs/data/boomerang/tip_mach.json
# Optimiser as in the public code's regression script: ten probes, σ 0.15 × 0.995 per
# iteration, one step on the weights per iteration, α fixed; it starts at 0.25 on every
# base (the public code starts near 0.35 each, but arbitrary weights here sum to at most 2).
name: boomerang
kind: boomerang
library: natural5000
bases: [seed00, seed10, seed20, seed30, seed40, seed50, seed60, seed70]
mode: arbitrary
initial_weights:
  {seed00: 0.25, seed10: 0.25, seed20: 0.25, seed30: 0.25, seed40: 0.25, seed50: 0.25,
   seed60: 0.25, seed70: 0.25}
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
