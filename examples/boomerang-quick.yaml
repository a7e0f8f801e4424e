# boomerang.yaml in minutes on two cores (see descent-quick.yaml for the lattice): the same
# launch, upright (Euler (π/2, 0, 0): span vertical, spin about the plane's normal), at
# (5, 0, 2.5) m/s, spinning about +y, for 0.03 s instead of 0.8 s (loss: the change of the
# distance from the start's vertical axis over the second half). p(α) is written out in SI:
# the paper gives the spin as 1e3 lattice units, which on these 1 cm cells would be 32 times
# the default's physical spin (4.03e-5 kg·m²/s).
name: boomerang-quick
kind: boomerang
library: builtin
bases: [single_wing, paired_wings, three_wings, five_wings, disk_seed, ribbon]
mode: arbitrary
alpha:
  euler: {low: [1.5707963267948966, 0.0, 0.0], high: [1.5707963267948966, 0.0, 0.0]}
  velocity: {low: [5.0, 0.0, 2.5], high: [5.0, 0.0, 2.5]}
  angular_momentum: {low: [0.0, 4.03125e-5, 0.0], high: [0.0, 4.03125e-5, 0.0]}
simulation:
  grid: 24
  dx: 0.01
  cells_per_unit: 1.5
  steps: 300
  record_every: 30
optimizer:
  kind: zerograds
  iterations: 5
  probes: 3
  surrogate_steps: 50
