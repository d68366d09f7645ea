#!/usr/bin/env bash
# Equal error per view after the speed work: lmo_tabletop.sh's run (the LM-O eight-object zoom NCF
# recipe on the tabletop renders, 10,000-step cosine schedule, seed 0) trained again with the
# code as it is now into $out/ncf_tabletop_now, stopped MINUTES after it starts (default 20), so
# that its validation curve can be laid over the one that the code of 5c6e7e1 trained
# ($out/ncf_tabletop, the run of docs/training.md "The tabletop composition") at the same views.
# Prints both curves (experiments/curves.py) and the steps' seconds from each log.csv.
#   LMO=path/to/lmo experiments/lmo_speed_match.sh [MINUTES]
set -euo pipefail
SCENES=tabletop
source "$(dirname "$0")/lmo_common.sh"
synth_train
train_pose ncf "$out/ncf_tabletop_now" 10000 --time-limit "${1:-20}"
for run in "$out/ncf_tabletop" "$out/ncf_tabletop_now"; do
    echo "$run"
    cat "$run/val.csv"
done
