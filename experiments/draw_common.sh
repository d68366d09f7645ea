# Shared by the scripts that score one object's estimates on a demo draw (source it):
#   object_targets TARGETS_JSON OBJ_ID OUT_JSON   the draw's targets of one object (error if none)
#   score DATA SPLIT RESULTS_CSV TARGETS_JSON EVAL_DIR   → "AR seconds-per-image"

object_targets() {
    .venv/bin/python - "$1" "$2" "$3" <<'PY'
import sys
from ncf.bop import load_targets, save_targets
kept = [t for t in load_targets(sys.argv[1]) if t.obj_id == int(sys.argv[2])]
if not kept:
    sys.exit(f"{sys.argv[1]}: no targets of obj_id {sys.argv[2]}")
save_targets(sys.argv[3], kept)
PY
}

score() {
    .venv/bin/ncf evaluate --dataset "$1" --split "$2" --results "$3" --targets "$4" \
        --out "$5" > /dev/null
    .venv/bin/python -c "import json,sys; s=json.load(open(sys.argv[1])); \
print(f\"{s['bop19_average_recall']:.3f} {s['bop19_average_time_per_image']:.3f}\")" \
        "$5/$(basename "$3" .csv)/scores_bop19.json"
}
