#!/usr/bin/env bash
# Inference settings of one object's shipped zoom model on a *tuning* draw of the demo's
# distribution (seed 3: used neither for training, validation nor the four test draws, so that
# a setting chosen here is then confirmed on the test draws, not picked on them). One setting
# changed at a time from the defaults; AR through the shipped detector and through GT boxes.
#   experiments/inference_sweep.sh OBJ_ID [METHOD] [SETTING ...]
#   experiments/inference_sweep.sh 4                   # the ruler's NCF, the default sweep
#   experiments/inference_sweep.sh 4 ncf "--zoom-cells 48"
#   RUN=outputs/levers/box_ncf_near-delta2.5 experiments/inference_sweep.sh 2 ncf \
#       "--near-probability 0.2"                    # a lever's run instead of the shipped one
# METHOD: ncf (default), bl-full or bl-visib. A SETTING is a quoted string of `ncf estimate`
# options; the defaults' row comes first. Each estimate's CSV is kept, so a rerun rescores it.
# → outputs/sweep/<method>_obj<id>.md (with RUN: outputs/sweep/<run name>_obj<id>.md)
set -euo pipefail
# shellcheck source=experiments/draw_common.sh
source "$(dirname "$0")/draw_common.sh"
obj=$1
method=${2:-ncf}
shift $(( $# > 1 ? 2 : 1 ))
names=([1]=pebble [2]=box [3]=can [4]=ruler)
run=${RUN:-ncf/weights/${names[$obj]}_$method}
name=$method
[ -n "${RUN:-}" ] && name=$(basename "$RUN")
demo=outputs/tune3
data=$demo/data
split=test3
[ -d "$data/$split" ] || OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} .venv/bin/ncf demo --out "$demo" \
    --test-seed 3 --workers 1
out=outputs/sweep/${name}_obj$obj
mkdir -p "$out"
targets=$out/targets.json
object_targets "$data/${split}_targets_bop19.json" "$obj" "$targets"
if [ $# -eq 0 ]; then
    set -- "--zoom-cells 24" "--zoom-cells 32" "--iterations 1000" "--threshold-mm 10" \
        "--threshold-mm 30" "--zoom-refine 2" "--zoom-depth-extent 1.5"
fi
set -- "" "$@"  # the defaults' row first: what every other row is read against
table=outputs/sweep/${name}_obj$obj.md
echo "| ${names[$obj]}, $name: setting | AR, own detector | AR, GT boxes | s / image (own) |" > "$table"
echo "|---|---|---|---|" >> "$table"
for setting in "$@"; do
    slug=$(setting_slug "${setting:-default}")
    own=$out/${slug}_demo-$split.csv
    gt=$out/${slug}-gt_demo-$split.csv
    # shellcheck disable=SC2086
    [ -f "$own" ] || .venv/bin/ncf estimate --run "$run" --run ncf/weights/detector \
        --dataset "$data" --split "$split" --targets "$targets" --obj-id "$obj" --out "$own" \
        $setting > /dev/null
    # shellcheck disable=SC2086
    [ -f "$gt" ] || .venv/bin/ncf estimate --run "$run" --dataset "$data" --split "$split" \
        --targets "$targets" --obj-id "$obj" --detections gt --out "$gt" $setting > /dev/null
    read -r ar_own secs _ < <(score "$data" "$split" "$own" "$targets" "$out/eval")
    read -r ar_gt _ < <(score "$data" "$split" "$gt" "$targets" "$out/eval")
    echo "| ${setting:-defaults} | $ar_own | $ar_gt | $secs |" | tee -a "$table"
done
cat "$table"
