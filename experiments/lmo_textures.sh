#!/usr/bin/env bash
# The textures lever on real images: the zoom-lite0 NCF of the photographs recipe (10,000 steps,
# tabletop renders) on renders whose tables and backgrounds are Debian's photographs and game
# textures (`ncf photos`: 1,515 images, ~/.cache/ncf/photos) against the same recipe on
# tabletop_v2 (scikit-image's few photos and procedural textures), the same settings and seeds
# otherwise; then each one through GT boxes on the 40 real LM-O images and on its own held-out
# renders (experiments/lmo_checkpoint.sh). PARALLEL=1 trains the two side by side, one core
# each. Resumable.
#   LMO=path/to/lmo [PHOTOS=~/.cache/ncf/photos] [PARALLEL=1] experiments/lmo_textures.sh [STEPS]
set -euo pipefail
export SCENES=tabletop
photos=${PHOTOS:-${NCF_CACHE:-$HOME/.cache/ncf}/photos}
[ -d "$photos" ] || { echo "error: $photos not found (run ncf photos first)" >&2; exit 2; }
steps=${1:-10000}
here=$(dirname "$0")
(source "$here/lmo_common.sh"; synth_train; synth_test)
(DATA=outputs/lmo_real/tabletop_photos BACKGROUNDS=$photos; source "$here/lmo_common.sh"
 synth_train; synth_test)
lane() {  # lane RUN DATA [BACKGROUNDS]
    (DATA=$2 BACKGROUNDS=${3:-}; source "$here/lmo_common.sh"
     train_pose ncf "$out/$1" "$steps" --preset zoom-lite0)
}
plain=(ncf_tabletop_v2_lite0 outputs/lmo_real/tabletop_v2)
textured=(ncf_tabletop_photos_lite0 outputs/lmo_real/tabletop_photos "$photos")
if [ "${PARALLEL:-0}" = 1 ]; then
    lane "${plain[@]}" > "outputs/lmo_real/${plain[0]}.log" 2>&1 &
    first=$!
    lane "${textured[@]}"
    wait "$first"
else
    lane "${plain[@]}"
    lane "${textured[@]}"
fi
DATA=${plain[1]} "$here/lmo_checkpoint.sh" "${plain[0]}"
DATA=${textured[1]} BACKGROUNDS=$photos "$here/lmo_checkpoint.sh" "${textured[0]}"
