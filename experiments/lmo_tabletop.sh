#!/usr/bin/env bash
# The composition lever on real images: lmo_real.sh's NCF recipe (one zoom network for the 8
# LM-O objects, 6,000 renders) on renders of the tabletop composition (SCENES=tabletop in
# lmo_common.sh) instead of scattered objects; nothing else changes. STEPS (default 10,000: the
# budget of the complete scatter run it is compared with, docs/training.md) sets the cosine
# schedule's length. Resumable; the training stops MINUTES after it starts (default: no limit)
# with a checkpoint.
# Learning-curve points: SCENES=tabletop experiments/lmo_checkpoint.sh ncf_tabletop
#   LMO=path/to/lmo [STEPS=N] experiments/lmo_tabletop.sh [MINUTES]
set -euo pipefail
SCENES=tabletop
source "$(dirname "$0")/lmo_common.sh"
limit=()
if [ -n "${1:-}" ]; then
    limit=(--time-limit "$1")
fi
synth_train
train_pose ncf "$out/ncf_tabletop" "${STEPS:-10000}" "${limit[@]}"
