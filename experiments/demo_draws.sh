#!/usr/bin/env bash
# The demo on four test draws of its distribution (seeds 12 — the default —, 5, 7, 9) with the
# shipped weights, then the per-object table of every method (experiments/demo_table.py). Each
# draw keeps its rendered test images (data/) and recomputes everything else, so that the
# numbers are those of the weights now in ncf/weights. ~5 min per draw on one core; JOBS=2 runs
# two draws at a time (one core each; each draw's log in outputs/demo<seed>.log).
#   experiments/demo_draws.sh            → outputs/demo, outputs/demo5, outputs/demo7, outputs/demo9
set -euo pipefail
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
jobs=${JOBS:-1}
draw() {
    local seed=$1 out
    out=outputs/demo$([ "$seed" = 12 ] || echo "$seed")
    rm -rf "$out"/{results,eval,correspondences,gallery,detections,report.html,occlusion.png}
    .venv/bin/ncf demo --out "$out" --test-seed "$seed" --workers 1
}
export -f draw
mkdir -p outputs
if [ "$jobs" = 1 ]; then
    for seed in 12 5 7 9; do draw "$seed"; done
else
    printf '%s\n' 12 5 7 9 | xargs -P "$jobs" -I{} bash -c 'draw {} > outputs/demo{}.log 2>&1'
fi
.venv/bin/python experiments/demo_table.py outputs/demo outputs/demo5 outputs/demo7 outputs/demo9
