#!/usr/bin/env bash
# The pretrained-features lever for the detector on real images: the recipe's detector
# (6,000 steps) on the renders of SCENES (default tabletop), once with the stacked hourglass
# from scratch (preset detector) and once with EfficientNet-Lite0 from ImageNet weights (preset
# detector-lite0; `ncf pretrained` first), the same data and budget; then each one's box recall
# (IoU >= 0.5, every peak) on the 40 real LM-O images and on held-out renders. PARALLEL=1 trains
# the two side by side, one core each. Resumable.
#   LMO=path/to/lmo [SCENES=scatter|tabletop] [PARALLEL=1] [PRESETS="A B"] experiments/lmo_detector_lever.sh [STEPS]
set -euo pipefail
SCENES=${SCENES:-tabletop}
source "$(dirname "$0")/lmo_common.sh"
steps=${1:-6000}
synth_train
synth_test
# PRESETS: the presets compared (default the two above; detector-lite0-320 is the lite0 at 320 x
# 240 instead of 192 x 144); run names detector_..._$SCENES.
read -r -a presets <<< "${PRESETS:-detector detector-lite0}"
runs=()
for preset in "${presets[@]}"; do runs+=("$out/${preset//-/_}_$SCENES"); done
if [ "${PARALLEL:-0}" = 1 ]; then
    lanes=()
    for i in "${!presets[@]}"; do
        train_detector "$steps" "${runs[$i]}" "${presets[$i]}" > "${runs[$i]}.log" 2>&1 &
        lanes+=($!)
    done
    wait "${lanes[@]}"
else
    for i in "${!presets[@]}"; do train_detector "$steps" "${runs[$i]}" "${presets[$i]}"; done
fi
for run in "${runs[@]}"; do
    name=$(basename "$run")
    detect_and_evaluate "$run" "$out/${name}_lmo-test.json" "$lmo" test \
        "$lmo/test_targets_bop19.json" "$out/eval/${name}_lmo-test"
    detect_and_evaluate "$run" "$out/${name}_test-synth.json" "$data" test_synth \
        "$data/test_synth_targets_bop19.json" "$out/eval/${name}_test-synth"
done
