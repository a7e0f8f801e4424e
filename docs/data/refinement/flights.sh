#!/usr/bin/env bash
# Seed flights on two nested levels against the uniform lattice of the finest spacing:
# natural5000's seed30 under the `paper` masses and the single wing seed90 under the
# `natural` masses, 0.8 s (8000 level-0 steps) released level from rest, on 41³ with one
# finer level (the fewest level cells that hold the seed: 24 for both), on uniform 81³
# (`--refine 2`: 16,000 steps of half the time step) and on uniform 41³; one thread a
# flight. A flight already in DIR is kept. Then the comparison as JSON on stdout:
#
#     bash docs/data/refinement/flights.sh DIR > docs/data/refinement/flights.json
set -eu
dir=$1
mkdir -p "$dir"
for case in "seed30 paper 24" "seed90 natural 24"; do
  set -- $case
  for lattice in "levels2:--levels 2 --level-cells $3" "uniform81:--refine 2" "uniform41:--levels 1"; do
    name=$1-$2-${lattice%%:*}
    [ -s "$dir/$name.json" ] || SAMARA_CPU_THREADS=1 .venv/bin/samara simulate \
      --library ../shared/seeds/natural5000 --weights "$1=1" --steps 8000 --mass-model "$2" \
      ${lattice#*:} --out "$dir/$name.npz" --json > "$dir/$name.json"
  done
done
PYTHONPATH=. .venv/bin/python docs/data/refinement/flights.py "$dir"
