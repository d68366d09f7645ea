#!/usr/bin/env bash
# The runs behind the shipped LM-O models (ncf/weights/lmo/METHOD): one network for the eight
# LM-O objects per method, on the photographs recipe of the real-photograph work — the tabletop
# renders (SCENES=tabletop, 6,000 images), ImageNet features (preset zoom-lite0 for the pose
# methods, detector-lite0 for the detector; `ncf pretrained` first), mild augmentation, batch 16,
# Adam 1e-3 with a cosine schedule; NCF with the near-surface head of the demo's recipe
# (λ_n 0.1: docs/training.md, "The head is the recipe now") — at a shipped model's budget:
#   ncf, bl-full, bl-visib  150,000 steps: 2.4M views, 300k per object;
#   detector                 25,000 steps: 400k images, ~350k object views per object (6-8
#                            targets per image).
# The three pose methods share data, recipe and budget; only the method differs. Each is a long
# run carried from machine to machine (docs/long_runs.md): it goes on from its run folder
# (outputs/lmo_real/ship_METHOD) where this machine has it, else from its snapshot
# runs/unfinished/lmo_METHOD.safetensors (rendering the data first where it is missing), else it
# renders the data and starts. It stops MINUTES after the script started (default 150) with a
# checkpoint; SNAPSHOT=1 then writes its snapshot (kept where the one there is less than
# EVERY_HOURS of training behind, default 6: a snapshot of these networks is ~25 MB, three of
# them behind the NCF's ~17 hours, ~75 MB of history; commit it with its README line).
# Learning-curve points on the real images: experiments/lmo_gap.sh ship_detector ship_ncf.
# PHOTOS=folder (e.g. ~/.cache/ncf/photos after `ncf photos`): the same recipe on renders whose
# tables and backgrounds are that folder's photographs and textures (lmo_common.sh: data
# tabletop_photos, run ship_METHOD_photos, snapshot lmo_METHOD_photos): the textures lever,
# experiments/lmo_textures.sh.
#   LMO=path/to/lmo [SNAPSHOT=1] [EVERY_HOURS=6] [PHOTOS=folder] experiments/lmo_ship.sh METHOD \
#       [MINUTES]
set -euo pipefail
SCENES=tabletop
source "$(dirname "$0")/lmo_common.sh"
method=${1:?usage: experiments/lmo_ship.sh ncf|bl-full|bl-visib|detector [MINUTES]}
case $method in
    ncf | bl-full | bl-visib | detector) ;;
    *)
        echo "error: METHOD=$method: ncf, bl-full, bl-visib or detector" >&2
        exit 2 ;;
esac
deadline=$(($(date +%s) + ${2:-150} * 60))
run=$out/ship_$method$variant
snapshot=runs/unfinished/lmo_$method$variant.safetensors
# minutes_left: what is left of the script's MINUTES, for --time-limit.
minutes_left() { awk -v s=$((deadline - $(date +%s))) 'BEGIN { printf "%.2f", (s > 6 ? s : 6) / 60 }'; }
if [ -f "$run/state.safetensors" ]; then
    .venv/bin/ncf train --resume --out "$run" --time-limit "$(minutes_left)"
elif [ -f "$snapshot" ]; then
    .venv/bin/ncf train --from-snapshot "$snapshot" --out "$run" --models "$lmo/models" \
        --time-limit "$(minutes_left)"
else
    synth_train
    case $method in
        ncf)
            train_pose ncf "$run" 150000 --preset zoom-lite0 --val-every 2500 \
                --near-weight 0.1 --time-limit "$(minutes_left)" ;;
        bl-full | bl-visib)
            train_pose "$method" "$run" 150000 --preset zoom-lite0 --val-every 2500 \
                --time-limit "$(minutes_left)" ;;
        detector)
            train_detector 25000 "$run" detector-lite0 --val-every 1000 \
                --time-limit "$(minutes_left)" ;;
    esac
fi
if [ "${SNAPSHOT:-0}" = 1 ]; then
    mkdir -p "$(dirname "$snapshot")"
    .venv/bin/ncf snapshot "$run" "$snapshot" --every-hours "${EVERY_HOURS:-6}"
fi
