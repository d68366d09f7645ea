#!/usr/bin/env bash
# Inference settings of one object's shipped zoom model on a *tuning* draw of the demo's
# distribution (seed 3: used neither for training, validation nor the four test draws, so that
# a setting chosen here is then confirmed on the test draws, not picked on them). One setting
# changed at a time from the defaults; AR through the shipped detector and through GT boxes.
#   experiments/inference_sweep.sh OBJ_ID [METHOD] [SETTING ...]
#   experiments/inference_sweep.sh 4                   # the ruler's NCF, the default sweep
#   experiments/inference_sweep.sh 4 ncf "--zoom-cells 48"
# METHOD: ncf (default), bl-full or bl-visib. A SETTING is a quoted string of `ncf estimate`
# options; the defaults' row comes first. Each estimate's CSV is kept, so a rerun rescores it.
# → outputs/sweep/<method>_obj<id>.md
set -euo pipefail
obj=$1
method=${2:-ncf}
shift $(( $# > 1 ? 2 : 1 ))
names=([1]=pebble [2]=box [3]=can [4]=ruler)
run=ncf/weights/${names[$obj]}_$method
demo=outputs/tune3
data=$demo/data
split=test3
[ -d "$data/$split" ] || OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} .venv/bin/ncf demo --out "$demo" \
    --test-seed 3 --workers 1
out=outputs/sweep/${method}_obj$obj
mkdir -p "$out"
targets=$out/targets.json
.venv/bin/python - "$data/${split}_targets_bop19.json" "$obj" "$targets" <<'PY'
import sys
from ncf.bop import load_targets, save_targets
kept = [t for t in load_targets(sys.argv[1]) if t.obj_id == int(sys.argv[2])]
if not kept:
    sys.exit(f"{sys.argv[1]}: no targets of obj_id {sys.argv[2]}")
save_targets(sys.argv[3], kept)
PY
if [ $# -eq 0 ]; then
    set -- "--zoom-cells 24" "--zoom-cells 32" "--iterations 1000" "--threshold-mm 10" \
        "--threshold-mm 30" "--zoom-refine 2" "--zoom-depth-extent 1.5"
fi
set -- "" "$@"  # the defaults' row first: what every other row is read against
table=outputs/sweep/${method}_obj$obj.md
echo "| ${names[$obj]}, $method: setting | AR, own detector | AR, GT boxes | s / image (own) |" > "$table"
echo "|---|---|---|---|" >> "$table"
score() {  # csv → "AR seconds-per-image"
    local name
    name=$(basename "$1" .csv)
    .venv/bin/ncf evaluate --dataset "$data" --split "$split" --results "$1" --out "$out/eval" \
        --targets "$targets" > /dev/null
    .venv/bin/python -c "import json,sys; s=json.load(open(sys.argv[1])); \
print(f\"{s['bop19_average_recall']:.3f} {s['bop19_average_time_per_image']:.3f}\")" \
        "$out/eval/$name/scores_bop19.json"
}
for setting in "$@"; do
    slug=$(echo "${setting:-default}" | tr -c 'a-z0-9.\n' '-' | sed 's/^-*//')
    own=$out/${slug}_demo-$split.csv
    gt=$out/${slug}-gt_demo-$split.csv
    # shellcheck disable=SC2086
    [ -f "$own" ] || .venv/bin/ncf estimate --run "$run" --run ncf/weights/detector \
        --dataset "$data" --split "$split" --targets "$targets" --obj-id "$obj" --out "$own" \
        $setting > /dev/null
    # shellcheck disable=SC2086
    [ -f "$gt" ] || .venv/bin/ncf estimate --run "$run" --dataset "$data" --split "$split" \
        --targets "$targets" --obj-id "$obj" --detections gt --out "$gt" $setting > /dev/null
    read -r ar_own secs < <(score "$own")
    read -r ar_gt _ < <(score "$gt")
    echo "| ${setting:-defaults} | $ar_own | $ar_gt | $secs |" | tee -a "$table"
done
cat "$table"
