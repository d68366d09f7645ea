#!/usr/bin/env bash
# The demo on four test draws of its distribution (seeds 12 — the default —, 5, 7, 9) with the
# shipped weights, then the per-object table of every method (experiments/demo_table.py). Each
# draw keeps its rendered test images (data/) and recomputes everything else, so that the
# numbers are those of the weights now in ncf/weights. ~5 min per draw on one core.
#   experiments/demo_draws.sh            → outputs/demo, outputs/demo5, outputs/demo7, outputs/demo9
set -euo pipefail
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
for seed in 12 5 7 9; do
    out=outputs/demo$([ "$seed" = 12 ] || echo "$seed")
    rm -rf "$out"/{results,eval,correspondences,gallery,detections,report.html,occlusion.png}
    .venv/bin/ncf demo --out "$out" --test-seed "$seed"
done
.venv/bin/python experiments/demo_table.py outputs/demo outputs/demo5 outputs/demo7 outputs/demo9
