#!/usr/bin/env bash
# The paper's ablations on the built-in test split with the shipped NCF weights:
# query step 5 / 10 / 20 mm (200 iterations) and RANSAC iterations 10 / 50 / 200 / 500 (10 mm).
set -euo pipefail
out=outputs/ablations
data=outputs/builtin_benchmark/data
[ -d "$data/test" ] || .venv/bin/ncf demo --out outputs/builtin_benchmark
runs=""
for run in ncf/weights/ncf_obj*; do runs="$runs --run $run"; done
mkdir -p "$out"
table="$out/ablations.md"
echo "| setting | AR | AR_MSSD | AR_MSPD | time / image (s) |" > "$table"
echo "|---|---|---|---|---|" >> "$table"
run_one() {  # name, extra estimate options
    csv="$out/$1_demo-test.csv"
    .venv/bin/ncf estimate $runs --dataset "$data" --split test --out "$csv" \
        --depth-range 300,700 "${@:2}"
    .venv/bin/ncf evaluate --dataset "$data" --split test --results "$csv" --out "$out/eval_$1" > /dev/null
    .venv/bin/python - "$out/eval_$1/scores_bop19.json" "$1" >> "$table" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"| {sys.argv[2]} | {s['bop19_average_recall']:.3f} | {s['bop19_average_recall_mssd']:.3f} "
      f"| {s['bop19_average_recall_mspd']:.3f} | {s['bop19_average_time_per_image']:.3f} |")
PY
}
for step in 5 10 20; do run_one "step${step}mm" --step-mm "$step"; done
for it in 10 50 200 500; do run_one "iter${it}" --iterations "$it"; done
run_one "coarse-to-fine" --levels 2
run_one "bf16" --precision bf16
cat "$table"
