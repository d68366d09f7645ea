#!/usr/bin/env bash
# Real images: the demo's zoom-mode recipe on `ncf synth` renders of the 8 LM-O models (LM
# camera, LM-O depth range, upper hemisphere), evaluated on the 40 real LM-O test images of the
# project's shared data (depth for one image only: AR over MSSD and MSPD). NCF and BL-full with
# the same budget, both through the detector trained on the same renders, and NCF through the
# GT boxes (an oracle). Resumable: rerun to go on; each stage runs on one core. PARALLEL=1 trains
# in two lanes at once, one core each: NCF then the detector, and BL-full (NCF's log goes to
# $out/ncf_lane.log).
#   LMO=path/to/lmo [PARALLEL=1] experiments/lmo_real.sh [NCF_STEPS] [DETECTOR_STEPS]
#   (default 20000, 6000)
set -euo pipefail
source "$(dirname "$0")/lmo_common.sh"
steps=${1:-20000}
detector_steps=${2:-6000}
synth_train
# NCF, then the detector, so that NCF from the image alone can be measured
# (experiments/lmo_checkpoint.sh) while BL-full, the longest run, trains.
if [ "${PARALLEL:-0}" = 1 ]; then
    (train_pose ncf "$out/ncf" "$steps" && train_detector "$detector_steps") \
        > "$out/ncf_lane.log" 2>&1 &
    ncf_lane=$!
    train_pose bl-full "$out/bl-full" "$steps"
    wait "$ncf_lane"
else
    train_pose ncf "$out/ncf" "$steps"
    train_detector "$detector_steps"
    train_pose bl-full "$out/bl-full" "$steps"
fi
detect_and_evaluate "$out/detector" "$out/detector_lmo-test.json" "$lmo" test \
    "$lmo/test_targets_bop19.json" "$out/eval"
for method in ncf bl-full; do
    estimate_and_evaluate "$out/eval" "$lmo" test "$out/${method//-/}_lmo-test.csv" \
        --run "$out/$method" --run "$out/detector"
done
estimate_and_evaluate "$out/eval" "$lmo" test "$out/ncfgtboxes_lmo-test.csv" --run "$out/ncf" \
    --detections gt
# The synthetic-to-real gap: the same models on held-out renders of the same distribution.
synth_test
detect_and_evaluate "$out/detector" "$out/detector_lmosynth-test-synth.json" "$data" test_synth \
    "$data/test_synth_targets_bop19.json" "$out/eval/detector_lmosynth-test-synth"
for method in ncf bl-full; do
    estimate_and_evaluate "$out/eval" "$data" test_synth \
        "$out/${method//-/}_lmosynth-test-synth.csv" --run "$out/$method" --run "$out/detector"
done
for f in "$out"/eval/*/per_object.md; do echo "== $f"; cat "$f"; done
