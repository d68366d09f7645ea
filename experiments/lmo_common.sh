# Sourced by lmo_real.sh, lmo_ship.sh, lmo_checkpoint.sh and the lever scripts: the LM-O objects, the render
# distribution of their splits, the training recipe and the scoring, defined once so that the
# scripts mean the same splits and the same runs.
lmo=${LMO:-../shared/data/lmo}
out=outputs/lmo_real
ids=1,5,6,8,9,10,11,12
# SCENES picks the render distribution, each in its own data folder: scatter (the first runs:
# objects scattered in the LM-O depth range, upper hemisphere) or tabletop (ncf synth
# --composition tabletop: the ranges are the 5-95 % quantiles that
# experiments/scene_statistics.py measures on LM-O's test annotations; denser clutter than the
# default, so that the visible fractions match too: docs/training.md, "The tabletop composition").
# The tabletop renders live in tabletop_v2: rendered again with the code since 3113c4f (occluders
# drawn among all the distractors), so that a snapshot's data can be rendered again on another
# machine. The lever runs of 2026-12-25 trained on the first render, $out/tabletop; DATA=folder
# points the scripts at another render of the same settings.
case ${SCENES:-scatter} in
    scatter)
        data=$out/data
        scene_options=(--depth-range 346,1500 --azimuth-range 0,6.283185307179586
                       --elevation-range 0,1.5707963267948966) ;;
    tabletop)
        data=$out/tabletop_v2
        scene_options=(--composition tabletop --tabletop-distance-mm 730,1110
                       --tabletop-elevation-deg 14,72 --tabletop-roll-deg 48
                       --tabletop-cluster-radius-mm 290,560 --tabletop-targets 6,8
                       --tabletop-upright-share 0.93 --tabletop-clutter 10,20
                       --tabletop-occluder-share 0.5) ;;
    *)
        echo "error: SCENES=${SCENES}: scatter or tabletop" >&2
        exit 2 ;;
esac
# PHOTOS=folder (e.g. ~/.cache/ncf/photos after `ncf photos`): the same scenes with that folder's
# photographs and textures as the photo crops, in their own data folder (tabletop_photos); the
# scripts name its runs and snapshots with $variant (the textures lever, lmo_textures.sh).
variant=
if [ -n "${PHOTOS:-}" ]; then
    [ -d "$PHOTOS" ] || { echo "error: PHOTOS=$PHOTOS: not a folder (run ncf photos)" >&2; exit 2; }
    data=$out/tabletop_photos BACKGROUNDS=$PHOTOS variant=_photos
fi
data=${DATA:-$data}
# BACKGROUNDS=folder: the renders' photographs and textures come from there (ncf synth
# --backgrounds; e.g. ~/.cache/ncf/photos after `ncf photos`) instead of scikit-image's few.
if [ -n "${BACKGROUNDS:-}" ]; then scene_options+=(--backgrounds "$BACKGROUNDS"); fi
[ -d "$lmo/models" ] && [ -d "$lmo/test" ] || {
    echo "error: $lmo/models or $lmo/test not found (set LMO=)" >&2
    exit 2
}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
# synth SPLIT NUM_IMAGES SEED: renders (or resumes) a split of the LM camera and the scenes of
# SCENES.
synth() {
    .venv/bin/ncf synth --models "$lmo/models" --obj-ids $ids --out "$data" --split "$1" \
        --num-images "$2" --seed "$3" "${scene_options[@]}" --workers "${WORKERS:-2}"
}
# The training renders and the validation renders.
synth_train() { synth train_synth 6000 30 && synth val_synth 100 31; }
# The held-out renders of the training distribution (the synthetic side of the gap).
synth_test() { synth test_synth 100 32; }
common=(--dataset "$data" --split train_synth --obj-ids $ids --optimizer adam --lr 1e-3
        --schedule cosine --precision auto --batch-size 16 --val-split val_synth --log-every 50
        --resume)
# train_pose METHOD OUT STEPS [OPTION...]: one zoom-mode pose run of the recipe (started, or
# resumed where OUT holds it).
train_pose() {
    local method=$1 run=$2 steps=$3
    shift 3
    .venv/bin/ncf train "${common[@]}" --method "$method" --preset zoom --out "$run" \
        --steps "$steps" --warmup-steps 500 --roll-deg 180 --jitter-scale 0.25 --val-every 1250 \
        --val-examples 48 --val-poses 48 --checkpoint-every 625 "$@"
}
# train_detector STEPS [OUT] [PRESET] [OPTION...]: the detector run of the recipe (default
# $out/detector, preset detector; detector-lite0 starts from ImageNet weights).
train_detector() {
    local steps=$1 run=${2:-$out/detector} preset=${3:-detector}
    shift $(($# < 3 ? $# : 3))
    .venv/bin/ncf train "${common[@]}" --method detector --preset "$preset" --out "$run" \
        --steps "$steps" --warmup-steps 300 --val-every 500 --val-examples 64 \
        --checkpoint-every 250 "$@"
}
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
