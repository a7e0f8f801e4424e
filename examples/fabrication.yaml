# Paper Sec. 9.5 — fabrication: the spin task (Sec. 9.2) in the space of five single-winged
# samaras, whose optimum is then cut from paper (`samara shape outline best.ply --out cut.svg`).
# The five bases are species of natural5000 that are single-winged samaras botanically:
# Securidaca inappendiculata (seed70), Tipuana tipu (seed80), Loeseneriella yunnanensis
# (seed90), Pterygota alata (seed110) and Ventilago leiocarpa (seed130). Their shot shapes
# are each one elongated blade, where the multi-winged species (Bluebird Vine, Hopea,
# Congea, Hiptage, Illigera…) spread their wings around the nut.
# The paper matches the wing's mass to double-layered paper and weights the nut with wire
# and tungsten putty: set simulation.seed_mass and nut_fraction to your prototype's.
name: fabrication
kind: spin
library: natural5000
bases: [seed70, seed80, seed90, seed110, seed130]
mode: barycentric
optimizer:
  kind: zerograds
  iterations: 100
