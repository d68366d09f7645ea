# Sourced by lmo_real.sh and lmo_checkpoint.sh: the LM-O objects, the render distribution of
# their splits and the scoring, defined once so that both scripts mean the same splits.
lmo=${LMO:-../shared/data/lmo}
out=outputs/lmo_real
data=$out/data
ids=1,5,6,8,9,10,11,12
[ -d "$lmo/models" ] && [ -d "$lmo/test" ] || {
    echo "error: $lmo/models or $lmo/test not found (set LMO=)" >&2
    exit 2
}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
# synth SPLIT NUM_IMAGES SEED: renders (or resumes) a split of the LM camera, LM-O depth range,
# upper hemisphere.
synth() {
    .venv/bin/ncf synth --models "$lmo/models" --obj-ids $ids --out "$data" --split "$1" \
        --num-images "$2" --seed "$3" --depth-range 346,1500 --azimuth-range 0,6.283185307179586 \
        --elevation-range 0,1.5707963267948966 --workers "${WORKERS:-2}"
}
# The held-out renders of the training distribution (the synthetic side of the gap).
synth_test() { synth test_synth 100 32; }
# estimate_and_evaluate EVAL_DIR DATASET SPLIT RESULTS_CSV RUN_OPTIONS...: MSSD + MSPD (no
# depth needed).
estimate_and_evaluate() {
    local eval_dir=$1 dataset=$2 split=$3 csv=$4
    shift 4
    .venv/bin/ncf estimate "$@" --dataset "$dataset" --split "$split" --out "$csv" --levels 1 \
        --precision auto
    .venv/bin/ncf evaluate --dataset "$dataset" --results "$csv" --errors mssd,mspd \
        --out "$eval_dir"
}
# detect_and_evaluate DETECTOR_RUN DETECTIONS_JSON DATASET SPLIT TARGETS EVAL_DIR: the
# detector's boxes on a split, every peak (--threshold 0), and their recall (IoU >= 0.5) of the
# best inst_count per target object: the boxes the pose estimates of the targets look through.
detect_and_evaluate() {
    local run=$1 json=$2 dataset=$3 split=$4 targets=$5 eval_dir=$6
    .venv/bin/ncf detect --run "$run" --dataset "$dataset" --split "$split" --out "$json" \
        --threshold 0
    .venv/bin/ncf evaluate --dataset "$dataset" --split "$split" --targets "$targets" \
        --detections "$json" --out "$eval_dir"
}
