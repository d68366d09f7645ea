#!/usr/bin/env bash
# The budget lever on real images: lmo_real.sh's NCF recipe (one zoom network for the 8 LM-O
# objects, 6,000 renders) at 150,000 steps instead of 20,000 — 2.4M views, 300k per object — a
# long run carried from machine to machine (docs/long_runs.md). It goes on from its run folder
# where this machine has it, else from its snapshot in runs/unfinished/ (rendering the data
# first where it is missing), else it renders the data and starts. It stops MINUTES after the
# script started (default 150) with a checkpoint; SNAPSHOT=1 then writes its snapshot into
# runs/unfinished/ (kept where the one there is less than two hours of training behind; commit
# it with its README line).
# Learning-curve points on the real images: experiments/lmo_checkpoint.sh ncf_long.
# Retired at step 24,826 for the photographs recipe (experiments/lmo_ship.sh); its snapshot is in
# the history: git show dd1a5a3:runs/unfinished/lmo_ncf.safetensors > \
#   runs/unfinished/lmo_ncf_scatter.safetensors
#   LMO=path/to/lmo [SNAPSHOT=1] experiments/lmo_long.sh [MINUTES]
set -euo pipefail
source "$(dirname "$0")/lmo_common.sh"
deadline=$(($(date +%s) + ${1:-150} * 60))
run=$out/ncf_long
snapshot=runs/unfinished/lmo_ncf_scatter.safetensors
# minutes_left: what is left of the script's MINUTES, for --time-limit.
minutes_left() { awk -v s=$((deadline - $(date +%s))) 'BEGIN { printf "%.2f", (s > 6 ? s : 6) / 60 }'; }
if [ -f "$run/state.safetensors" ]; then
    .venv/bin/ncf train --resume --out "$run" --time-limit "$(minutes_left)"
elif [ -f "$snapshot" ]; then
    .venv/bin/ncf train --from-snapshot "$snapshot" --out "$run" --models "$lmo/models" \
        --time-limit "$(minutes_left)"
else
    synth_train
    train_pose ncf "$run" 150000 --time-limit "$(minutes_left)"
fi
if [ "${SNAPSHOT:-0}" = 1 ]; then
    mkdir -p "$(dirname "$snapshot")"
    .venv/bin/ncf snapshot "$run" "$snapshot" --every-hours 2
fi
