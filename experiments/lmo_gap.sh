#!/usr/bin/env bash
# The report of the real-image gap (outputs/lmo_real/gap/report.md): each pose run given, from
# the image alone (through DETECTOR) and through the GT boxes, on the 40 real LM-O images and on
# held-out renders of the training distribution (test_synth of SCENES, default tabletop), MSSD +
# MSPD, then experiments/gap_report.py's tables (AR, renders/real, per object, per visible
# fraction) and, where runs named *ncf* and *bl-full* are both given, NCF over BL-full at equal
# detection. VSD needs depth, which one real image has: vsd.md scores that image alone. Runs are
# folders of outputs/lmo_real; resumable (each estimate is).
#   LMO=path/to/lmo [SCENES=...] experiments/lmo_gap.sh DETECTOR POSE_RUN [POSE_RUN...]
# e.g. experiments/lmo_gap.sh ship_detector ship_ncf ship_bl-full ship_bl-visib
set -euo pipefail
SCENES=${SCENES:-tabletop}
source "$(dirname "$0")/lmo_common.sh"
if [ $# -lt 2 ]; then
    echo "usage: experiments/lmo_gap.sh DETECTOR POSE_RUN [POSE_RUN...]" >&2
    exit 2
fi
detector=$1
shift
gap=$out/gap
mkdir -p "$gap"
WORKERS=${WORKERS:-1} synth_test > /dev/null
# the one real image with depth, as a targets file of its own
depth_targets=$gap/targets_with_depth.json
.venv/bin/python - "$lmo" "$depth_targets" <<'EOF'
import json, sys
from pathlib import Path
root, out = Path(sys.argv[1]), Path(sys.argv[2])
targets = json.loads((root / "test_targets_bop19.json").read_text())
keep = [t for t in targets
        if (root / "test" / f"{t['scene_id']:06d}" / "depth" / f"{t['im_id']:06d}.png").is_file()]
out.write_text(json.dumps(keep))
EOF
rows=()
ratios=()
rm -f "$gap/vsd.rows"
for run in "$@"; do
    [ -f "$out/$run/weights.safetensors" ] || { echo "error: $out/$run: no run" >&2; exit 2; }
    name=${run//[-_]/}
    for source in detector gt; do
        if [ $source = gt ]; then boxes=(--detections gt); label="$run, GT boxes"; tag=gt
        else boxes=(--run "$out/$detector"); label="$run, $detector"; tag=det; fi
        estimate_and_evaluate "$gap/eval" "$lmo" test "$gap/$name$tag"_lmo-test.csv \
            --run "$out/$run" "${boxes[@]}"
        estimate_and_evaluate "$gap/eval" "$data" test_synth \
            "$gap/$name$tag"_lmosynth-test-synth.csv --run "$out/$run" "${boxes[@]}"
        rows+=(--row "$label" "$gap/eval/$name$tag"_lmo-test \
               "$gap/eval/$name$tag"_lmosynth-test-synth)
        if [ -s "$depth_targets" ]; then
            .venv/bin/ncf evaluate --dataset "$lmo" --results "$gap/$name$tag"_lmo-test.csv \
                --targets "$depth_targets" --errors vsd,mssd,mspd \
                --out "$gap/eval_vsd" > /dev/null
            echo "| $label | $(.venv/bin/python -c "import json, sys
s = json.load(open(sys.argv[1]))
print(' | '.join(f'{s[k]:.3f}' for k in ('bop19_average_recall', 'bop19_average_recall_vsd',
      'bop19_average_recall_mssd', 'bop19_average_recall_mspd')))" \
                "$gap/eval_vsd/$name$tag"_lmo-test/scores_bop19.json) |" >> "$gap/vsd.rows"
        fi
    done
done
for run in "$@"; do
    case $run in *bl-full*) baseline=$run ;; esac
done
for run in "$@"; do
    case $run in *ncf*)
        [ -n "${baseline:-}" ] && ratios+=(--ratio "$run, $detector" "$baseline, $detector"
                                           --ratio "$run, GT boxes" "$baseline, GT boxes") ;;
    esac
done
.venv/bin/python experiments/gap_report.py "${rows[@]}" "${ratios[@]}" --out "$gap/report.md"
if [ -f "$gap/vsd.rows" ]; then
    { echo "| method, boxes | AR | VSD | MSSD | MSPD |"; echo "|---|---|---|---|---|"
      sort -u "$gap/vsd.rows"; } > "$gap/vsd.md"
    rm "$gap/vsd.rows"
    echo "wrote $gap/vsd.md (the real image with depth alone)"
fi
