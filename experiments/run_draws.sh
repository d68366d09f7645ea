#!/usr/bin/env bash
# One pose run folder (a lever's, or a shipped one to read it against) on one object's targets
# of the four demo test draws (seeds 12 / 5 / 7 / 9, the folders `experiments/demo_draws.sh`
# writes), through the shipped detector and through GT boxes: AR per draw and the mean, and the
# pose recall through GT boxes (the share of targets with MSSD < 0.1 d).
#   experiments/run_draws.sh RUN OBJ_ID [SETTING]
#   experiments/run_draws.sh outputs/levers/box_ncf_near 2
#   experiments/run_draws.sh ncf/weights/box_ncf 2          # the same table for the shipped run
#   experiments/run_draws.sh ncf/weights/box_ncf 2 "--ray-band 2"   # an inference setting
# SETTING: a quoted string of `ncf estimate` options (as experiments/inference_sweep.sh takes).
# Each estimate's CSV is kept under outputs/draws/<run name>[_<setting>]/, so a rerun only
# rescores; the run name is the folder's (NAME=... names a run whose folder's name is not
# its own, e.g. a curriculum's stage `full`). → outputs/draws/<run name>[_<setting>]_obj<id>.md
set -euo pipefail
# shellcheck source=experiments/draw_common.sh
source "$(dirname "$0")/draw_common.sh"
run=$1
obj=$2
setting=${3:-}
name=${NAME:-$(basename "$run")}
[ "$(dirname "$run")" = ncf/weights ] && name=shipped_$name
[ -n "$setting" ] && name=${name}_$(setting_slug "$setting")
out=outputs/draws/$name
mkdir -p "$out"
table=outputs/draws/${name}_obj$obj.md
echo "| $run${setting:+ $setting}, obj $obj: draw (seed) | AR, own detector | AR, GT boxes |" \
    "pose recall, GT boxes |" > "$table"
echo "|---|---|---|---|" >> "$table"
owns=() gts=() recalls=()
for seed in 12 5 7 9; do
    demo=outputs/demo$seed split=test$seed
    [ "$seed" = 12 ] && demo=outputs/demo split=test
    data=$demo/data
    if [ ! -d "$data/$split" ]; then
        echo "error: $data/$split missing (experiments/demo_draws.sh)" >&2
        exit 2
    fi
    targets=$out/targets_$split.json
    object_targets "$data/${split}_targets_bop19.json" "$obj" "$targets"
    own=$out/own_demo-$split.csv
    gt=$out/gt_demo-$split.csv
    # shellcheck disable=SC2086
    [ -f "$own" ] || .venv/bin/ncf estimate --run "$run" --run ncf/weights/detector \
        --dataset "$data" --split "$split" --targets "$targets" --obj-id "$obj" \
        --out "$own" $setting > /dev/null
    # shellcheck disable=SC2086
    [ -f "$gt" ] || .venv/bin/ncf estimate --run "$run" --dataset "$data" --split "$split" \
        --targets "$targets" --obj-id "$obj" --detections gt --out "$gt" $setting > /dev/null
    read -r ar_own _ < <(score "$data" "$split" "$own" "$targets" "$out/eval")
    read -r ar_gt _ recall < <(score "$data" "$split" "$gt" "$targets" "$out/eval")
    echo "| $split ($seed) | $ar_own | $ar_gt | $recall |" | tee -a "$table"
    owns+=("$ar_own") gts+=("$ar_gt") recalls+=("$recall")
done
mean() {
    .venv/bin/python -c "import sys; v = [float(a) for a in sys.argv[1:]]; \
print(f'{sum(v) / len(v):.3f}')" "$@"
}
echo "| mean | $(mean "${owns[@]}") | $(mean "${gts[@]}") | $(mean "${recalls[@]}") |" \
    | tee -a "$table"
