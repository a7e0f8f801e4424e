#!/usr/bin/env bash
# Usage: docs/data/convergence/run.sh ROOT [LEVELS...]   (from the repository's root)
# Flies the convergence study's seeds 1 s from rest under the `paper` and `natural` masses on
# the task's 41³ box at each of LEVELS (default 1 2 3; finer levels fitted to each seed), one
# thread, into ROOT/L<levels>/<mass model>. Resumable: a folder keeps the seeds it has flown
# at the same lattice. MODELS="paper" (or "natural") flies one mass model, so that two runs
# share two cores; GRID (default 41) and SEEDS (keys joined by commas) fly other seeds on
# another box, for those whose reach the finer levels' blocks on 41³ cannot hold.
# Then: collect.py ROOT [ROOT...] > convergence.json
set -eu
root=$1; shift
levels=("$@"); [ ${#levels[@]} -gt 0 ] || levels=(1 2 3)
seeds=${SEEDS:-seed30,seed70,seed80,seed90,seed100,seed110,seed120,seed130}
for level in "${levels[@]}"; do
  for model in ${MODELS:-paper natural}; do
    out=$root/L$level/$model
    mkdir -p "$out"
    cells=(); [ "$level" -gt 1 ] && cells=(--level-cells fit)
    SAMARA_CPU_THREADS=1 .venv/bin/samara study fidelity --mass-model "$model" --wall regularised \
      --grid "${GRID:-41}" --levels "$level" "${cells[@]}" --seeds "$seeds" --out "$out" --json \
      > "$out/result.json"
  done
done
