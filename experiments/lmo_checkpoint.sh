#!/usr/bin/env bash
# A learning-curve point on real images while `experiments/lmo_real.sh` trains: the current
# checkpoint of one of its runs (ncf or bl-full), through GT boxes, on the 40 real LM-O test
# images and on the held-out renders of the training distribution (test_synth), MSSD + MSPD.
# The run folder is copied first (outputs/lmo_real/snapshots/METHOD-STEP), so the estimate reads
# one checkpoint even if the training rewrites its weights meanwhile. One core, ~3 min for NCF.
#   LMO=path/to/lmo experiments/lmo_checkpoint.sh [METHOD]        (default ncf)
# → outputs/lmo_real/snapshots/eval/<method>gtboxes<step>_{lmo-test,lmosynth-test-synth}/
set -euo pipefail
lmo=${LMO:-../shared/data/lmo}
method=${1:-ncf}
out=outputs/lmo_real
run=$out/$method
[ -d "$lmo/test" ] || { echo "error: $lmo/test not found (set LMO=)" >&2; exit 2; }
[ -f "$run/weights.safetensors" ] || {
    echo "error: $run/weights.safetensors not found (run experiments/lmo_real.sh first)" >&2
    exit 2
}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
# test_synth: the same split (same seed) that lmo_real.sh renders at its end.
.venv/bin/ncf synth --models "$lmo/models" --obj-ids 1,5,6,8,9,10,11,12 --out "$out/data" \
    --split test_synth --num-images 100 --seed 32 --depth-range 346,1500 \
    --azimuth-range 0,6.283185307179586 --elevation-range 0,1.5707963267948966 > /dev/null
step=$(.venv/bin/python -c "import sys; from ncf.runs import Run
print(Run.read(sys.argv[1]).trained_steps())" "$run")
snapshot=$out/snapshots/$method-$step
if [ ! -d "$snapshot" ]; then
    mkdir -p "$snapshot.partial"
    cp -r "$run/config.json" "$run/weights.safetensors" "$run/objects" "$snapshot.partial/"
    mv "$snapshot.partial" "$snapshot"
fi
name=${method//-/}gtboxes$step
for dataset in real synth; do
    if [ $dataset = real ]; then
        root=$lmo split=test csv=$out/snapshots/${name}_lmo-test.csv
    else
        root=$out/data split=test_synth csv=$out/snapshots/${name}_lmosynth-test-synth.csv
    fi
    .venv/bin/ncf estimate --run "$snapshot" --detections gt --dataset "$root" --split $split \
        --out "$csv" --levels 1 --precision auto
    .venv/bin/ncf evaluate --dataset "$root" --results "$csv" --errors mssd,mspd \
        --out "$out/snapshots/eval"
done
