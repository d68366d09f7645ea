#!/usr/bin/env bash
# Inference ablations of the shipped zoom-mode NCF on the built-in test split, through the
# shipped detector: the query grid (diameter / 8, 16, 32), RANSAC iterations 10 / 50 / 200 /
# 500, the refinement through a zoom onto the first pose (0, 1, 2), coarse-to-fine and bf16.
set -euo pipefail
out=outputs/ablations
data=outputs/builtin_benchmark/data
[ -d "$data/test" ] || .venv/bin/ncf demo --out outputs/builtin_benchmark
runs="--run ncf/weights/pebble_ncf --run ncf/weights/detector"
# the targets of the objects every shipped method knows (the demo writes it when that is fewer
# than the split's): objects without a model would count as misses
targets=outputs/builtin_benchmark/eval/targets_bop19_test.json
[ -f "$targets" ] && runs="$runs --targets $targets" && evaluate_targets="--targets $targets"
mkdir -p "$out"
table="$out/ablations.md"
echo "| setting | AR | AR_VSD | AR_MSSD | AR_MSPD | time / image (s) |" > "$table"
echo "|---|---|---|---|---|---|" >> "$table"
run_one() {  # name, extra estimate options
    csv="$out/$1_demo-test.csv"
    .venv/bin/ncf estimate $runs --dataset "$data" --split test --out "$csv" "${@:2}"
    .venv/bin/ncf evaluate --dataset "$data" --results "$csv" --out "$out/eval" \
        ${evaluate_targets:-} > /dev/null
    .venv/bin/python - "$out/eval/$1_demo-test/scores_bop19.json" "$1" >> "$table" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"| {sys.argv[2]} | {s['bop19_average_recall']:.3f} | {s['bop19_average_recall_vsd']:.3f} "
      f"| {s['bop19_average_recall_mssd']:.3f} | {s['bop19_average_recall_mspd']:.3f} "
      f"| {s['bop19_average_time_per_image']:.3f} |")
PY
}
for cells in 8 16 32; do run_one "cells${cells}" --zoom-cells "$cells"; done
for it in 10 50 500; do run_one "iter${it}" --iterations "$it"; done
for refine in 0 2; do run_one "refine${refine}" --zoom-refine "$refine"; done
run_one "coarse-to-fine" --levels 1
run_one "bf16" --precision bf16
cat "$table"
