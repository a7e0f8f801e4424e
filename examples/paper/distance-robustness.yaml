# Paper Sec. 9.3's comparison with and without p(α) at a budget two cores can fly:
#   samara study paper distance --robustness --task examples/paper/distance-robustness.yaml
# The physics of distance.yaml: thrown at 10 m/s along +x, each Euler angle uniform in ±0.3 rad,
# 0.8 s of flight, loss −x − z + |y| at the end (fly far and high with little drift); the same
# 0.2 m box, seed size (12.5 mm a template unit) and lattice velocities (the throw is 0.04
# lattice units a step, its Mach number unchanged).
# Reduced, and why: distance.yaml's comparison (two tasks of 100 iterations × 8 flights of
# 40,000 steps on 41³, then 14 designs × 12 re-flights) is about 1770 flights of 198 CPU s
# (its start), some 97 core-hours. Here:
# - the lattice is 0.75× as fine in space and time (31³ cells of 6.67 mm, 30,000 steps of
#   26.7 µs, 1.875 cells a template unit): 61–63 CPU s a flight (the start's blend and seed90
#   alone), about 0.31× a flight on 41³; τ − 0.5 is 0.75× the full lattice's, the seed spans
#   0.75× as many cells, and the room a seed has about its centre of mass is 6.7 template
#   units (7.0 on 41³);
# - four of the eleven bases, every third species (seed00, seed30, seed60, seed90), at the
#   same start of 0.2 on each;
# - 10 iterations of the centre and three probes per arm (80 flights for both arms), against
#   100 × (1 + 7);
# - the protocol's full evaluation: the start, the four bases and the two arms' designs under
#   the same 12 fresh α (84 flights).
# The flights' costs are docs/results/bench-flight/*.json (SAMARA_CPU_THREADS=1 samara bench
# flight --task FILE --design start|seed90 --json: one thread, Exp* included, with the 2 cores
# at load averages 11–15, which inflates CPU time too).
# 164 flights × 61–63 CPU s ≈ 2.8–2.9 core-hours (and a flight more for each sample redrawn
# after a divergence). ZeroGrads keeps the task's settings (σ 0.10, ×0.99 an iteration; three
# Adam steps of lr 0.01 on the weights), so in 10 iterations a weight moves at most about 0.3
# from the start: both arms' designs stay near it, and a difference between them is what 10
# iterations can find, not what 100 would.
name: paper-distance-robustness
kind: distance
library: natural5000
bases: [seed00, seed30, seed60, seed90]
mode: arbitrary
weight_sum_max: 3
initial_weights: {seed00: 0.2, seed30: 0.2, seed60: 0.2, seed90: 0.2}
alpha:
  euler: {low: [-0.3, -0.3, -0.3], high: [0.3, 0.3, 0.3]}
  velocity: {low: [10.0, 0.0, 0.0], high: [10.0, 0.0, 0.0]}
simulation:
  grid: 31
  dx: 6.666666666666667e-3
  dt: 2.6666666666666667e-5
  steps: 30000
  cells_per_unit: 1.875
  record_every: 300
optimizer:
  kind: zerograds
  iterations: 10
  probes: 3
  sigma: 0.10
  sigma_decay: 0.99
