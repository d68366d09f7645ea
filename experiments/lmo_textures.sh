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
if [ "$method" = cross ]; then
    SCENES=tabletop
    source "$here/lmo_common.sh"
    cross=$out/textures_cross
    plain=$out/tabletop_v2 textured=$out/tabletop_photos
    for run in ship_ncf ship_ncf_photos ship_detector ship_detector_photos; do
        [ -f "$out/$run/weights.safetensors" ] || { echo "error: $out/$run: no run" >&2; exit 2; }
    done
    # NCF through GT boxes on the other render's held-out images
    estimate_and_evaluate "$cross/eval" "$textured" test_synth \
        "$cross/shipncfgt_lmosynth-test-synth.csv" --run "$out/ship_ncf" --detections gt
    estimate_and_evaluate "$cross/eval" "$plain" test_synth \
        "$cross/shipncfphotosgt_lmosynth-test-synth.csv" --run "$out/ship_ncf_photos" \
        --detections gt
    # each detector on both renders' held-out images (its own one's: as the other's, for one table)
    detect_and_evaluate "$out/ship_detector" "$cross/shipdetector_on_v2-test-synth.json" \
        "$plain" test_synth "$plain/test_synth_targets_bop19.json" \
        "$cross/eval/shipdetector_on_v2-test-synth"
    detect_and_evaluate "$out/ship_detector" "$cross/shipdetector_on_photos-test-synth.json" \
        "$textured" test_synth "$textured/test_synth_targets_bop19.json" \
        "$cross/eval/shipdetector_on_photos-test-synth"
    detect_and_evaluate "$out/ship_detector_photos" \
        "$cross/shipdetectorphotos_on_v2-test-synth.json" "$plain" test_synth \
        "$plain/test_synth_targets_bop19.json" \
        "$cross/eval/shipdetectorphotos_on_v2-test-synth"
    # each NCF through each detector on the real images (photos through photos is
    # lmo_checkpoint.sh's)
    estimate_and_evaluate "$cross/eval" "$lmo" test "$cross/shipncfdetship_lmo-test.csv" \
        --run "$out/ship_ncf" --run "$out/ship_detector"
    estimate_and_evaluate "$cross/eval" "$lmo" test "$cross/shipncfdetphotos_lmo-test.csv" \
        --run "$out/ship_ncf" --run "$out/ship_detector_photos"
    estimate_and_evaluate "$cross/eval" "$lmo" test "$cross/shipncfphotosdetship_lmo-test.csv" \
        --run "$out/ship_ncf_photos" --run "$out/ship_detector"
    exit 0
fi
[ -d "$photos" ] || { echo "error: $photos not found (run ncf photos first)" >&2; exit 2; }
PHOTOS=$photos "$here/lmo_ship.sh" "$method" "${2:-150}"
case $method in
    ncf)
        DATA=outputs/lmo_real/tabletop_photos BACKGROUNDS=$photos SCENES=tabletop \
            DETECTOR=ship_detector_photos "$here/lmo_checkpoint.sh" ship_ncf_photos ;;
    detector)
        (DATA=outputs/lmo_real/tabletop_photos BACKGROUNDS=$photos SCENES=tabletop
         source "$here/lmo_common.sh"
         run=$out/ship_detector_photos
         detect_and_evaluate "$run" "$out/ship_detector_photos_lmo-test.json" "$lmo" test \
             "$lmo/test_targets_bop19.json" "$out/eval/ship_detector_photos_lmo-test"
         detect_and_evaluate "$run" "$out/ship_detector_photos_test-synth.json" "$data" \
             test_synth "$data/test_synth_targets_bop19.json" \
             "$out/eval/ship_detector_photos_test-synth") ;;
esac
