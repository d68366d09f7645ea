#!/usr/bin/env bash
# Real LM-O check: train the small preset on renders of LM-O models (LM camera, LM-O depth
# range), estimate on the 40 real test images of ../shared/data/lmo, evaluate MSSD and MSPD
# (no depth: no VSD). Usage: experiments/lmo_real.sh [OBJ_IDS] [STEPS]   (default: 1 and 20000)
set -euo pipefail
objs=${1:-1}
steps=${2:-20000}
lmo=../shared/data/lmo
out=outputs/lmo_real
[ -d "$lmo" ] || { echo "error: $lmo not found" >&2; exit 2; }
runs=""
for obj in ${objs//,/ }; do
    data="$out/data_obj$obj"
    .venv/bin/ncf synth --models "$lmo/models" --obj-ids "$obj" --out "$data" --split train_synth \
        --num-images 5000 --depth-range 346,1500 --workers 2
    .venv/bin/ncf synth --models "$lmo/models" --obj-ids "$obj" --out "$data" --split val_synth \
        --num-images 40 --depth-range 346,1500 --workers 2 --seed 1
    .venv/bin/ncf train --dataset "$data" --split train_synth --obj-id "$obj" --preset small \
        --out "$out/run_obj$obj" --steps "$steps" --val-split val_synth --precision bf16 \
        --optimizer adam --lr 3e-4 --workers 1 --resume
    runs="$runs --run $out/run_obj$obj"
done
.venv/bin/ncf estimate $runs --dataset "$lmo" --split test --out "$out/ncf_lmo-test.csv" \
    --levels 1 --precision bf16
.venv/bin/ncf evaluate --dataset "$lmo" --split test --results "$out/ncf_lmo-test.csv" --out "$out/eval"
cat "$out/eval/per_object.md"
