#!/usr/bin/env bash
# NCF vs BL-full vs BL-visib on the occluded built-in test split; prints the method table.
# Usage: experiments/builtin_benchmark.sh [--train]   (--train: retrain every model first)
set -euo pipefail
out=outputs/builtin_benchmark
.venv/bin/ncf demo --out "$out" "$@"
for method in ncf blfull blvisib; do
    echo "$method: $(cat "$out/eval/${method/blfull/bl-full}/scores_bop19.json" 2>/dev/null | tr -d '\n ' || true)"
done
