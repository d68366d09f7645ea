#!/usr/bin/env bash
# A learning-curve point on real images while `experiments/lmo_real.sh` trains: the current
# checkpoint of one of its pose runs (ncf or bl-full) on the 40 real LM-O test images and on
# held-out renders of the training distribution (test_synth), MSSD + MSPD, through GT boxes and,
# once lmo_real.sh has a detector checkpoint, through it (the image alone). Each run folder is
# copied first (outputs/lmo_real/snapshots/RUN-STEP), so the estimate reads one checkpoint even
# if the training rewrites its weights meanwhile. One core, ~3 min per estimate set for NCF.
#   LMO=path/to/lmo [DETECTOR=RUN] experiments/lmo_checkpoint.sh [METHOD]        (default ncf)
# METHOD and DETECTOR name run folders in outputs/lmo_real (DETECTOR default detector, e.g.
# ship_detector).
# → outputs/lmo_real/snapshots/eval/<method>{gtboxes,<detector><D>-}<step>_{lmo-test,lmosynth-test-synth}
#   and the detector's box recall: .../eval/<detector><D>_{lmo-test,lmosynth-test-synth}
#   (run names without - and _; the default detector's boxes are det<D>-).
set -euo pipefail
source "$(dirname "$0")/lmo_common.sh"
method=${1:-ncf}
[ -f "$out/$method/weights.safetensors" ] || {
    echo "error: $out/$method/weights.safetensors not found (run experiments/lmo_real.sh first)" >&2
    exit 2
}
WORKERS=${WORKERS:-1} synth_test > /dev/null
# snapshot NAME: copies outputs/lmo_real/NAME as it is now; prints "STEP PATH".
snapshot() {
    local run=$out/$1 step
    step=$(.venv/bin/python -c "import sys; from ncf.runs import Run
print(Run.read(sys.argv[1]).trained_steps())" "$run")
    local copy=$out/snapshots/$1-$step
    if [ ! -d "$copy" ]; then
        rm -rf "$copy.partial"
        mkdir -p "$copy.partial"
        cp -r "$run/config.json" "$run/weights.safetensors" "$run/objects" "$copy.partial/"
        mv "$copy.partial" "$copy"
    fi
    echo "$step $copy"
}
# score NAME BOX_OPTIONS...: the snapshot on the real images and on test_synth.
score() {
    local name=${method//[-_]/}$1
    shift
    estimate_and_evaluate "$out/snapshots/eval" "$lmo" test \
        "$out/snapshots/${name}_lmo-test.csv" --run "$pose_run" "$@"
    estimate_and_evaluate "$out/snapshots/eval" "$data" test_synth \
        "$out/snapshots/${name}_lmosynth-test-synth.csv" --run "$pose_run" "$@"
}
# (assignments, so that set -e stops the script when a snapshot fails)
taken=$(snapshot "$method")
read -r step pose_run <<< "$taken"
score "gtboxes$step" --detections gt
# detect NAME DATASET SPLIT TARGETS: the detector snapshot's box recall on a split.
detect() {
    detect_and_evaluate "$detector_run" "$out/snapshots/$1.json" "$2" "$3" "$4" \
        "$out/snapshots/eval/$1"
}
detector=${DETECTOR:-detector}
if [ -f "$out/$detector/weights.safetensors" ]; then
    taken=$(snapshot "$detector")
    read -r detector_step detector_run <<< "$taken"
    tag=${detector//[-_]/}
    detect "$tag$detector_step"_lmo-test "$lmo" test "$lmo/test_targets_bop19.json"
    detect "$tag$detector_step"_lmosynth-test-synth "$data" test_synth \
        "$data/test_synth_targets_bop19.json"
    [ "$tag" = detector ] && tag=det
    score "$tag$detector_step-$step" --run "$detector_run"
fi
