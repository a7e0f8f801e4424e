#!/usr/bin/env bash
# The Sec. 9.2 samara column's optimised design and its fastest base, seed20, on the
# `validate` lattice (61³, dx 3.33 mm, dt 66.7 µs, 12,000 steps: 0.8 s) under the `shell`
# and `paper` masses, without the positivity limiter, each released from rest at Euler
# angles (0.003, -0.002, 0.004), the regularised wall; one thread a flight. Then one JSON
# of the four flights on stdout:
#
#     bash docs/data/divergence/finer.sh DIR > docs/data/divergence/finer.json
set -eu
dir=$1
mkdir -p "$dir"
for m in shell paper; do
  for w in "seed30=0.52,seed10=0.23,seed60=0.20,seed20=0.05" "seed20=1"; do
    tag=$(echo "$w" | tr '=,.' '__p')-$m
    [ -s "$dir/$tag.json" ] || SAMARA_CPU_THREADS=1 .venv/bin/samara simulate \
      --library ../shared/seeds/natural5000 --weights "$w" --mode barycentric \
      --fidelity validate --steps 8000 --mass-model $m --euler 0.003,-0.002,0.004 \
      --out "$dir/$tag.npz" --json > "$dir/$tag.json"
  done
done
.venv/bin/python - "$dir" <<'PY'
import json, sys
from pathlib import Path
rows = []
for path in sorted(Path(sys.argv[1]).glob("*.json")):
    run = json.loads(path.read_text())
    rows.append({
        "weights": run["weights"],
        "mass_model": run["mass_model"]["name"],
        "positivity": run["positivity"],
        "wall": run["wall"],
        "steps": run["steps"],
        "max_mach": run["diagnostics"]["max_mach"],
        "final_position": run["final_position"],
        "final_velocity": run["final_velocity"],
        "final_angular_velocity": run["final_angular_velocity"],
    })
print(json.dumps({"lattice": "validate (61³, dx 3.33 mm, dt 66.7 µs)", "flights": rows}, indent=1))
PY
