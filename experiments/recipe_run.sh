#!/usr/bin/env bash
# One zoom-mode run with the demo's pose recipe (`ncf train --recipe demo-pose`) on the demo data,
# any method and objects, extra `ncf train` options last (they override the recipe's); resumable:
# rerun to go on, or with a larger STEPS to train longer. One core (OMP_NUM_THREADS=1).
#   experiments/recipe_run.sh pebble_ncf ncf 1 20000                  # the shipped NCF
#   experiments/recipe_run.sh pebble_bl-full bl-full 1 20000          # the shipped BL-full
#   experiments/recipe_run.sh four_ncf ncf 1,2,3,4 30000              # one network, four objects
#   experiments/recipe_run.sh ncf_jitter10 ncf 1,2,3,4 30000 --jitter-scale 0.10
# → outputs/final/NAME (val.csv: the learning curve; experiments/curves.py prints it), log NAME.log
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: $0 NAME METHOD OBJ_IDS STEPS [ncf train options]" >&2; exit 2; }
name=$1 method=$2 objects=$3 steps=$4
shift 4
experiments/demo_data.sh > /dev/null
mkdir -p outputs/final
OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} .venv/bin/ncf train --recipe demo-pose --method "$method" \
    --dataset outputs/demo_training/data --split train_big --obj-ids "$objects" \
    --out "outputs/final/$name" --steps "$steps" --val-split val_zoom --resume "$@" \
    >> "outputs/final/$name.log" 2>&1
