# Shared by the scripts that score one object's estimates on a demo draw (source it):
#   object_targets TARGETS_JSON OBJ_ID OUT_JSON   the draw's targets of one object (error if none)
#   score DATA SPLIT RESULTS_CSV TARGETS_JSON EVAL_DIR
#       → "AR seconds-per-image pose-recall" (pose recall: the share of the targets with
#         MSSD < 0.1 d, pooled over the objects of TARGETS_JSON)
#   setting_slug SETTING   a string of `ncf estimate` options as a file-name part
#                          ("--ray-band 2" → ray-band-2)

setting_slug() {
    echo "$1" | tr -c 'a-z0-9.\n' '-' | sed 's/^-*//'
}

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
    .venv/bin/python - "$5/$(basename "$3" .csv)" <<'PY'
import json, sys
scores = json.load(open(f"{sys.argv[1]}/scores_bop19.json"))
objects = json.load(open(f"{sys.argv[1]}/per_object.json"))
hits = sum(o["recall_mssd_0.1d"] * o["instances"] for o in objects)
recall = hits / sum(o["instances"] for o in objects)
ar, secs = scores["bop19_average_recall"], scores["bop19_average_time_per_image"]
print(f"{ar:.3f} {secs:.3f} {recall:.3f}")
PY
}
