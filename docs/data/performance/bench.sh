#!/bin/bash
# The coupled step's benchmarks of docs/studies/performance.md: `samara bench lbm --json` on
# 41³ with the procedural single wing, all cores, in interleaved rounds (one sample of each
# configuration a round, so that a change in the machine's speed reaches all of them); one
# JSON object a line on stdout, each with its configuration's name and the load average.
# Usage: [BASELINE=DIR] docs/data/performance/bench.sh [ROUNDS] > docs/data/performance/bench.jsonl
# BASELINE: a checkout of an earlier commit (e.g. a git worktree), whose native
# configurations run in the same rounds with this checkout's environment, named
# NAME@COMMIT: what a change of the kernels bought, on the same machine and load.
set -euo pipefail
rounds=${1:-3} here=$(cd "$(dirname "$0")/../../.." && pwd)
base=${BASELINE:-}
declare -A runs=(
  [single]="--steps 500 --repeats 3"
  [batch4]="--steps 300 --repeats 3 --batch 4"
  [sample]="--steps 10000 --repeats 1"
  [taichi]="--steps 200 --repeats 3 --kernels taichi"
)
tag() {  # tag NAME: one line of JSON, the run's name and round in front
  python3 -c "import json,sys; d=json.load(sys.stdin); print(json.dumps({'run': '$1', 'round': $round, **d}), flush=True)"
}
[ -n "$base" ] && commit=$(git -C "$base" rev-parse --short HEAD)
for round in $(seq "$rounds"); do
  for name in single batch4 sample taichi; do
    # shellcheck disable=SC2086
    (cd "$here" && .venv/bin/samara bench lbm --grid 41 ${runs[$name]} --json) | tag "$name"
    if [ -n "$base" ] && [ "$name" != taichi ]; then
      # shellcheck disable=SC2086
      (cd "$base" && PYTHONPATH="$base" "$here/.venv/bin/python" -c \
        "import sys, cli; sys.argv[0] = 'samara'; cli.main()" \
        bench lbm --grid 41 ${runs[$name]} --json) | tag "$name@$commit"
    fi
  done
done
