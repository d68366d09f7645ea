#!/usr/bin/env bash
# Zoom-mode NCF training levers, one change at a time from `base`, each a learning curve
# (val.csv: coordinate and SDF errors and pose recall on 48 held-out instances of val_zoom
# against views seen and training seconds; views/s from log.csv). docs/training.md has them.
#   experiments/levers.sh NAME [NAME ...]     → outputs/levers/NAME (resumable: rerun to go on)
#   VIEWS=400000 experiments/levers.sh base  (default 200,000 views per run)
# One core per run (OMP_NUM_THREADS=1), so two levers can run side by side.
set -euo pipefail
data=${DATA:-outputs/demo_training/data}
views=${VIEWS:-200000}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
experiments/demo_data.sh >/dev/null
for name in "$@"; do
    batch=16 split=train_synth objects=1 preset=zoom extra=()
    case $name in
        base) ;;                                            # pebble, 1,500 renders, 64² zoom
        renders) split=train_big ;;                         # 10,000 renders
        large) preset=zoom-large ;;                         # 128 channels, wider MLP
        crop96) preset=zoom-96 ;;                           # 96² zoom
        cosine) extra=(--schedule cosine --warmup-steps 500) ;;
        points2k) extra=(--zoom-samples-per-view 2048) ;;
        batch32) batch=32 ;;
        lr3e-3) extra=(--lr 3e-3) ;;
        no-jitter) extra=(--jitter-shift 0 --jitter-scale 0) ;;
        four-objects) split=train_big objects=1,2,3,4 ;;    # one network for the four objects
        *) echo "unknown lever $name" >&2; exit 2 ;;
    esac
    steps=$(( views / batch ))
    every=$(( 10000 / batch ))
    .venv/bin/ncf train --recipe zoom-lever --dataset "$data" --split "$split" \
        --obj-ids "$objects" --out "outputs/levers/$name" --preset "$preset" \
        --batch-size "$batch" --steps "$steps" --val-split val_zoom --val-every "$every" \
        --checkpoint-every "$every" --resume "${extra[@]}"
done
