#!/usr/bin/env bash
# NCF vs BL-full vs BL-visib (and NCF through GT boxes) on the occluded built-in test split with
# the shipped (or freshly trained) weights; prints each method's BOP scores.
# Usage: experiments/builtin_benchmark.sh [--test-seed S] [--train]
set -euo pipefail
out=outputs/builtin_benchmark
.venv/bin/ncf demo --out "$out" "$@"
for scores in "$out"/eval/*/scores_bop19.json; do
    echo "$(basename "$(dirname "$scores")"): $(tr -d '\n ' < "$scores")"
done
