#!/usr/bin/env bash
# A learning-curve point on real images while `experiments/lmo_real.sh` trains: the current
# checkpoint of one of its pose runs (ncf or bl-full) on the 40 real LM-O test images and on
# held-out renders of the training distribution (test_synth), MSSD + MSPD, through GT boxes and,
# once lmo_real.sh has a detector checkpoint, through it (the image alone). Each run folder is
# copied first (outputs/lmo_real/snapshots/RUN-STEP), so the estimate reads one checkpoint even
# if the training rewrites its weights meanwhile. One core, ~3 min per estimate set for NCF.
#   LMO=path/to/lmo experiments/lmo_checkpoint.sh [METHOD]        (default ncf)
# → outputs/lmo_real/snapshots/eval/<method>{gtboxes,det<D>-}<step>_{lmo-test,lmosynth-test-synth}/
set -euo pipefail
lmo=${LMO:-../shared/data/lmo}
method=${1:-ncf}
out=outputs/lmo_real
[ -d "$lmo/test" ] || { echo "error: $lmo/test not found (set LMO=)" >&2; exit 2; }
[ -f "$out/$method/weights.safetensors" ] || {
    echo "error: $out/$method/weights.safetensors not found (run experiments/lmo_real.sh first)" >&2
    exit 2
}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
# test_synth: the same split (same seed) that lmo_real.sh renders at its end.
.venv/bin/ncf synth --models "$lmo/models" --obj-ids 1,5,6,8,9,10,11,12 --out "$out/data" \
    --split test_synth --num-images 100 --seed 32 --depth-range 346,1500 \
    --azimuth-range 0,6.283185307179586 --elevation-range 0,1.5707963267948966 > /dev/null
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
# (an assignment, so that set -e stops the script when a snapshot fails)
taken=$(snapshot "$method")
read -r step pose_run <<< "$taken"
boxes=("gtboxes$step" --detections gt)
if [ -f "$out/detector/weights.safetensors" ]; then
    taken=$(snapshot detector)
    read -r detector_step detector_run <<< "$taken"
    boxes+=("det$detector_step-$step" --run "$detector_run")
fi
# estimate_and_evaluate NAME BOX_OPTIONS...: on the real images and on test_synth.
estimate_and_evaluate() {
    local name=${method//-/}$1
    shift
    for dataset in real synth; do
        if [ $dataset = real ]; then
            root=$lmo split=test csv=$out/snapshots/${name}_lmo-test.csv
        else
            root=$out/data split=test_synth csv=$out/snapshots/${name}_lmosynth-test-synth.csv
        fi
        .venv/bin/ncf estimate --run "$pose_run" "$@" --dataset "$root" --split $split \
            --out "$csv" --levels 1 --precision auto
        .venv/bin/ncf evaluate --dataset "$root" --results "$csv" --errors mssd,mspd \
            --out "$out/snapshots/eval"
    done
}
estimate_and_evaluate "${boxes[@]:0:3}"
[ ${#boxes[@]} -eq 3 ] || estimate_and_evaluate "${boxes[@]:3}"
