# `make run`: design a seed that spins (paper Sec. 9.2's task: loss −|ω_z| at the end of the
# flight) from natural single-winged samaras of ../shared/seeds/natural5000: seed70
# (Securidaca inappendiculata), seed90 (Loeseneriella yunnanensis) and seed130 (Ventilago
# leiocarpa). Arbitrary weights started at seed90 alone, the fastest spinner of the three on
# its own (the paper starts Sec. 9.2 at its fastest base; from the uniform blend five
# iterations ended slower than seed90), ZeroGrads-expectation with the paper's σ schedule,
# each release with its Euler angles uniform in ±0.005 rad.
# The default flight configuration (41³ cells of 5 mm, dt = 0.1 ms, 0.5 g, 30 % in the nut)
# shortened to 2000 steps (0.2 s of flight), and a small budget (5 iterations of the
# centre and three probes), so that the design and its evaluation
# (`samara study paper`: every design re-flown under 8 fresh α, `make run`'s
# --reflights) fit in 10 minutes on 2 cores.
name: run
kind: spin
library: natural5000
bases: [seed70, seed90, seed130]
mode: arbitrary
initial_weights: {seed70: 0, seed90: 1, seed130: 0}
simulation:
  steps: 2000
optimizer:
  kind: zerograds
  iterations: 5
  probes: 3
  sigma: 0.15
  sigma_decay: 0.99
