#!/bin/bash
# `samara bench lbm --json` (41³, 300 coupled steps, one thread, median of 3) of the code
# before the recursive regularisation (a git worktree of it at $1) and of this checkout,
# in interleaved rounds in one invocation; one JSON object a line on stdout.
# Usage: docs/data/divergence/bench.sh OLD_WORKTREE [ROUNDS]
set -euo pipefail
old=$1 rounds=${2:-3} here=$(cd "$(dirname "$0")/../../.." && pwd)
for round in $(seq "$rounds"); do
  for side in old new; do
    dir=$here; [ "$side" = old ] && dir=$old
    (cd "$dir" && PYTHONPATH=$dir OMP_NUM_THREADS=1 SAMARA_CPU_THREADS=1 \
      "$here/.venv/bin/samara" bench lbm --steps 300 --repeats 3 --kernels native --json) |
      python3 -c "import json,sys; d=json.load(sys.stdin); print(json.dumps({'code': '$side', 'round': $round, **d}))"
  done
done
