#!/bin/bash
# The coupled step's benchmarks of docs/studies/performance.md: `samara bench lbm --json` on
# 41³ with the procedural single wing, all cores, in interleaved rounds (one sample of each
# configuration a round, so that a change in the machine's speed reaches all of them); one
# JSON object a line on stdout, each with its configuration's name and the load average.
# Usage: docs/data/performance/bench.sh [ROUNDS] > docs/data/performance/bench.jsonl
set -euo pipefail
rounds=${1:-3} here=$(cd "$(dirname "$0")/../../.." && pwd)
declare -A runs=(
  [single]="--steps 500 --repeats 3"
  [batch4]="--steps 300 --repeats 3 --batch 4"
  [sample]="--steps 10000 --repeats 1"
  [taichi]="--steps 200 --repeats 3 --kernels taichi"
)
for round in $(seq "$rounds"); do
  for name in single batch4 sample taichi; do
    # shellcheck disable=SC2086
    (cd "$here" && .venv/bin/samara bench lbm --grid 41 ${runs[$name]} --json) |
      python3 -c "import json,sys; d=json.load(sys.stdin); print(json.dumps({'run': '$name', 'round': $round, **d}), flush=True)"
  done
done
