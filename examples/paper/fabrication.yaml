# Paper Sec. 9.5 at the public code's settings: the spin task (loss −|ω_z| at the end) in the
# space of five single-winged samaras of the 19,768-vertex library (seed70 Securidaca
# inappendiculata, seed80 Tipuana tipu, seed90 Loeseneriella yunnanensis, seed110 Pterygota
# alata, seed130 Ventilago leiocarpa), arbitrary weights with their sum capped at 3, started at
# seed130 alone; ZeroGrads-expectation with 100 iterations of the centre and five probes
# (σ 0.10, ×0.99 an iteration), each release with its Euler angles uniform in ±0.05 rad.
# The flight of the paper prototype: 33³ cells over 0.125 m (dx = 3.90625 mm), dt = 0.1 ms,
# 15,000 steps (1.5 s), the seed at 2.2 cells per template unit, and the prototype's masses
# (the `prototype` mass model): a 0.08 g nut at (−0.08, 0.12, 0.01) template units of the shot
# shape, a wing of double-layered paper (0.074 kg/m²) and a steel wire 0.4 mm across (1.6 ×
# 7.86 g/cm³ × its cross-section = 1.58 g/m) from (1.00, 4.60) to (0.28, 0.28) along the
# leading edge. The public code's "40 %" nut share is not used by its mass sums: the nut is
# the 0.08 g, the wing and the wire come on top (about 0.2 g in all). The public code stops no
# flight for its speed; here a flight past the Mach limit is refused, and without the positivity
# limiter (docs/studies/mass-models.md) seed130, the start, leaves it before the flight ends,
# so it is on.
name: paper-fabrication
kind: spin
library: natural19768
bases: [seed70, seed80, seed90, seed110, seed130]
mode: arbitrary
weight_sum_max: 3
initial_weights: {seed70: 0, seed80: 0, seed90: 0, seed110: 0, seed130: 1}
alpha:
  euler: {low: [-0.05, -0.05, -0.05], high: [0.05, 0.05, 0.05]}
simulation:
  grid: 33
  dx: 0.00390625
  steps: 15000
  cells_per_unit: 2.2
  mass_model: prototype
  prototype:
    nut_mass: 8.0e-5
    nut_at: [-0.08, 0.12, 0.01]
    leaf_density: 0.074
    wire_from: [1.00, 4.60, 0.01]
    wire_to: [0.28, 0.28, 0.01]
    wire_density: 1.5805e-3
  positivity: true
  record_every: 150
optimizer:
  kind: zerograds
  iterations: 100
  probes: 5
  sigma: 0.10
  sigma_decay: 0.99
