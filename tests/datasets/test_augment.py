import hashlib

import numpy as np
import pytest
from PIL import Image, ImageEnhance

from ncf.datasets.augment import AUGMENTATIONS, PilEnhance, augment, mild


def image(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 255, (64, 64, 3), np.uint8)


@pytest.mark.parametrize("name", AUGMENTATIONS)
def test_a_recipe_is_a_function_of_the_examples_generator(name):
    rgb = image()
    a = augment(rgb, np.random.default_rng([3, 7]), name)
    assert a.dtype == np.uint8 and a.shape == rgb.shape
    assert np.array_equal(a, augment(rgb, np.random.default_rng([3, 7]), name))
    others = [augment(rgb, np.random.default_rng([3, i]), name) for i in range(20)]
    assert len({o.tobytes() for o in others}) > 10  # draws differ between examples


def test_mild_is_the_recipe_every_earlier_run_trained_with():
    """The same bytes as before the recipes had names (the digest of that version's output):
    the shipped runs and the long runs in runs/unfinished/ go on with the same data."""
    rgb = image(1)
    out = augment(rgb, np.random.default_rng(5))
    assert np.array_equal(out, mild(rgb, np.random.default_rng(5)))
    assert hashlib.sha256(out.tobytes()).hexdigest()[:16] == "f40d8d86b11e7ec1"


@pytest.mark.parametrize("name, untouched", [("cosypose", 0.6 * 0.7 * 0.7 * 0.5 * 0.7),
                                             ("strong", 0.2)])  # fmt: skip
def test_the_recipes_apply_with_their_probabilities(name, untouched):
    """CosyPose: no operation applies with the product of the five (1 − p); GDR-Net: the block
    is skipped with 1 − 0.8 (all of its thirteen operations missing adds < 0.01)."""
    rgb = image(2)
    same = [np.array_equal(augment(rgb, np.random.default_rng([9, i]), name), rgb)
            for i in range(1500)]  # fmt: skip
    assert np.mean(same) == pytest.approx(untouched, abs=0.03)


def test_the_strong_recipe_changes_images_far_more_than_the_mild_one():
    rgb = image(3)
    change = {name: np.mean([np.abs(augment(rgb, np.random.default_rng(i), name).astype(int)
                                    - rgb).mean() for i in range(200)])
              for name in AUGMENTATIONS}  # fmt: skip
    assert change["strong"] > 1.5 * change["mild"] and change["cosypose"] > 1.5 * change["mild"]


def test_the_pil_operations_are_pils():
    rgb = image(4)
    op = PilEnhance("Contrast", (3.0, 3.0), p=1.0)
    expected = np.asarray(ImageEnhance.Contrast(Image.fromarray(rgb)).enhance(3.0))
    assert np.array_equal(op(image=rgb)["image"], expected)


def test_an_unknown_recipe_is_refused():
    with pytest.raises(ValueError, match="choose from mild, cosypose, strong"):
        augment(image(), np.random.default_rng(0), "wild")
