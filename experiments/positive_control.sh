#!/usr/bin/env bash
# The positive control: an easy distribution that the zoom pipeline must learn quickly, so that
# a broken pipeline shows at once and is never mistaken for slow learning. One object (the
# pebble), one instance per image, no distractors, no occluders, no table, always seen from the
# same direction (only the roll about the viewing axis varies), 300–700 mm. Trains the zoom
# preset for 48,000 views (~15 min on one core) and estimates held-out images of the same
# distribution through GT boxes: AR and pose recall should be high (a broken pipeline gives 0).
set -euo pipefail
out=outputs/positive_control
easy=(--objects builtin --obj-ids 1 --width 320 --height 240 --depth-range 300,700
      --targets-per-image 1,1 --distractors-per-image 0,0 --occluded-share 0
      --partial-view-share 0 --ground-plane-share 0 --azimuth-range 0,0
      --elevation-range 0.8,0.8 --workers "${WORKERS:-2}")
.venv/bin/ncf synth "${easy[@]}" --out "$out/data" --split train --num-images 500 --seed 40
.venv/bin/ncf synth "${easy[@]}" --out "$out/data" --split test --num-images 50 --seed 41
OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} .venv/bin/ncf train --dataset "$out/data" --split train --obj-ids 1 \
    --preset zoom --out "$out/run" --optimizer adam --lr 1e-3 --schedule cosine \
    --warmup-steps 200 --precision auto --batch-size 16 --steps 3000 --roll-deg 180 \
    --val-split test --val-every 500 --val-examples 48 --val-poses 48 --resume
.venv/bin/ncf estimate --run "$out/run" --detections gt --dataset "$out/data" --split test \
    --out "$out/ncf_easy-test.csv"
.venv/bin/ncf evaluate --dataset "$out/data" --results "$out/ncf_easy-test.csv" --out "$out/eval"
