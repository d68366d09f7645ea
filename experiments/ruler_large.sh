#!/usr/bin/env bash
# The ruler at the `zoom-96-large` network, its shipped recipe (docs/training.md §4, "A second
# training seed of the ruler's large network", and §5): its three runs one after the other, each
# resumable and each followed by its four test draws (`experiments/run_draws.sh`), then NCF's
# ratio to BL-full at the one network.
#   OMP_NUM_THREADS=2 experiments/ruler_large.sh       # rerun to go on where it stopped
#   1. NCF, the recipe's λ_n 0.1, seed 1  → outputs/levers/ruler_ncf_near-large-seed1
#      (drawn with all correspondences and with its ray band, "--ray-band 2")
#   2. BL-full, the same network           → outputs/final/ruler_bl-full-large
#   3. BL-visib, the same network          → outputs/final/ruler_bl-visib-large
# A finished run returns at once and a drawn estimate is only scored again, so each rerun skips
# to the first unfinished stage. ~12 h on two AVX2 cores (per step with validations, alone:
# NCF 0.6–0.85 s, BL-full 0.79–0.93 s, BL-visib 0.7–1.06 s), ~3 min per draw table.
# → outputs/draws/{ruler_ncf_near-large-seed1,ruler_bl-full-large,...}_obj4.md and, last, the
#   ratio of NCF's mean AR from the image alone (with the band) to BL-full's, and the bar's 1.3.
# These are the ruler's shipped runs: copied to outputs/final/ruler_{ncf,bl-full,bl-visib}, then
# experiments/train_demo_weights.py copies them into ncf/weights (docs/training.md §4, "BL-visib
# with the same network, and the ruler shipped at it").
set -euo pipefail
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
network=(--preset zoom-96-large)
ncf=outputs/levers/ruler_ncf_near-large-seed1
mkdir -p outputs/levers
experiments/demo_data.sh > /dev/null
echo "1/3 NCF: $ncf (log $ncf.log)"
.venv/bin/python experiments/near_head.py ruler_ncf --near-weight 0.1 "${network[@]}" --seed 1 \
    --out "$ncf" >> "$ncf.log" 2>&1
experiments/run_draws.sh "$ncf" 4 | tail -1
experiments/run_draws.sh "$ncf" 4 "--ray-band 2" | tail -1
baseline() {  # STAGE METHOD
    local run=outputs/final/ruler_$2-large
    echo "$1/3 $2: $run (log $run.log)"
    experiments/recipe_run.sh "ruler_$2-large" "$2" 4 20000 "${network[@]}" \
        --zoom-samples-along-rays 4000
    experiments/run_draws.sh "$run" 4 | tail -1
}
baseline 2 bl-full
baseline 3 bl-visib
mean_own() { awk -F' [|] ' '/^[|] mean/ {print $2}' "outputs/draws/$1_obj4.md"; }
ncf_ar=$(mean_own ruler_ncf_near-large-seed1_ray-band-2)
full_ar=$(mean_own ruler_bl-full-large)
visib_ar=$(mean_own ruler_bl-visib-large)
.venv/bin/python - "$ncf_ar" "$full_ar" "$visib_ar" <<'EOF'
import sys

ncf, full, visib = (float(a) for a in sys.argv[1:])
print(f"ruler, own detector, four draws: NCF (B = 2) {ncf:.3f}, BL-full {full:.3f}, "
      f"BL-visib {visib:.3f}; NCF / BL-full {ncf / full:.2f}x (the bar: 1.3x, "
      f"{'passed' if ncf >= 1.3 * full else 'not passed'})")
EOF
