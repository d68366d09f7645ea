#!/usr/bin/env bash
# The synthetic data of the demo's distribution (DemoRecipe in ncf/app/demo.py: the four
# built-in objects, 320×240, 300–700 mm, upper hemisphere, 60 % of the targets occluded), for
# training and the training experiments. Resumable; the same seeds give the same files.
#   train_synth  1,500 images, seed 10 (the levers' base: experiments/levers.sh)
#   val_synth       40 images, seed 11 (a small validation split)
#   val_zoom       200 images, seed 13 (the validation split of the recipe and the levers)
#   train_big   10,000 images, seed 20 (the recipe's training split: the shipped models)
# The demo's test split uses seed 12; none of these seeds is a test seed.
set -euo pipefail
data=${DATA:-outputs/demo_training/data}
workers=${WORKERS:-2}
synth() {
    .venv/bin/ncf synth --objects builtin --out "$data" --split "$1" --num-images "$2" --seed "$3" \
        --width 320 --height 240 --depth-range 300,700 --azimuth-range 0,6.283185307179586 \
        --elevation-range 0.2,1.3 --workers "$workers"
}
synth train_synth 1500 10
synth val_synth 40 11
synth val_zoom 200 13
synth train_big 10000 20
