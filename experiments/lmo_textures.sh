#!/usr/bin/env bash
# The textures lever on real images: the ship recipe of METHOD (experiments/lmo_ship.sh: tabletop
# renders, ImageNet features, mild augmentation, the 150,000- or 25,000-step cosine schedule) on
# renders whose tables and backgrounds are Debian's photographs and game textures (`ncf photos`:
# ~1,500 images in ~/.cache/ncf/photos) instead of scikit-image's few photos and procedural
# textures; the same settings, seeds and schedule otherwise, so that it compares with the ship run
# (ship_METHOD, on tabletop_v2) at equal steps. It trains for MINUTES (default 150; resumable),
# then scores its checkpoint: NCF through GT boxes (and through ship_detector_photos where that
# exists) on the 40 real LM-O images and on its own held-out renders (lmo_checkpoint.sh), the
# detector by its box recall on both. The ship run's points at the same step come from
# lmo_checkpoint.sh ship_ncf (DETECTOR=ship_detector) on tabletop_v2. The two renders share
# every pose (the same seeds): only the photographs on the tables and behind differ.
# `cross` then scores the four runs as their folders hold them (run it when none is training):
# each network on the other render's held-out images (through GT boxes, box recall), and each NCF
# through each detector on the real images, into outputs/lmo_real/textures_cross.
#   LMO=path/to/lmo [PHOTOS=~/.cache/ncf/photos] experiments/lmo_textures.sh ncf|detector [MINUTES]
#   LMO=path/to/lmo experiments/lmo_textures.sh cross
set -euo pipefail
here=$(dirname "$0")
method=${1:?usage: experiments/lmo_textures.sh ncf|detector|cross [MINUTES]}
case $method in
    ncf | detector | cross) ;;
    *)
        echo "error: METHOD=$method: ncf, detector or cross" >&2
        exit 2 ;;
esac
photos=${PHOTOS:-${NCF_CACHE:-$HOME/.cache/ncf}/photos}
export SCENES=tabletop
if [ "$method" = cross ]; then
    PHOTOS=
    source "$here/lmo_common.sh"
    cross=$out/textures_cross
    plain=$out/tabletop_v2 textured=$out/tabletop_photos
    for run in ship_ncf ship_ncf_photos ship_detector ship_detector_photos; do
        [ -f "$out/$run/weights.safetensors" ] || { echo "error: $out/$run: no run" >&2; exit 2; }
    done
    # gt_boxes NCF DATA NAME: the NCF through GT boxes on a render's held-out images
    gt_boxes() {
        estimate_and_evaluate "$cross/eval" "$2" test_synth "$cross/${3}_lmosynth-test-synth.csv" \
            --run "$out/$1" --detections gt
    }
    # recall DETECTOR DATA NAME: the detector's box recall on a render's held-out images
    recall() {
        detect_and_evaluate "$out/$1" "$cross/$3.json" "$2" test_synth \
            "$2/test_synth_targets_bop19.json" "$cross/eval/$3"
    }
    # real NCF DETECTOR NAME: the NCF through the detector on the real images
    real() {
        estimate_and_evaluate "$cross/eval" "$lmo" test "$cross/${3}_lmo-test.csv" \
            --run "$out/$1" --run "$out/$2"
    }
    gt_boxes ship_ncf "$textured" shipncfgt
    gt_boxes ship_ncf_photos "$plain" shipncfphotosgt
    recall ship_detector "$plain" shipdetector_on_v2-test-synth
    recall ship_detector "$textured" shipdetector_on_photos-test-synth
    recall ship_detector_photos "$plain" shipdetectorphotos_on_v2-test-synth
    # (the textured NCF through the textured detector is lmo_checkpoint.sh's)
    real ship_ncf ship_detector shipncfdetship
    real ship_ncf ship_detector_photos shipncfdetphotos
    real ship_ncf_photos ship_detector shipncfphotosdetship
    exit 0
fi
export PHOTOS=$photos
"$here/lmo_ship.sh" "$method" "${2:-150}"
case $method in
    ncf) DETECTOR=ship_detector_photos "$here/lmo_checkpoint.sh" ship_ncf_photos ;;
    detector)
        (source "$here/lmo_common.sh"
         run=$out/ship_detector$variant
         detect_and_evaluate "$run" "$out/ship_detector_photos_lmo-test.json" "$lmo" test \
             "$lmo/test_targets_bop19.json" "$out/eval/ship_detector_photos_lmo-test"
         detect_and_evaluate "$run" "$out/ship_detector_photos_test-synth.json" "$data" \
             test_synth "$data/test_synth_targets_bop19.json" \
             "$out/eval/ship_detector_photos_test-synth") ;;
esac
