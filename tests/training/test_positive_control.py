"""The positive control, fast: the whole zoom-mode pipeline must learn what it sees.

Six instances of the toy dataset, no augmentation, zooms exactly on the GT: 300 training steps
of the tiny zoom preset, then the whole method — GT boxes → zoom → features → field → RANSAC —
on the same images must find at least half of the poses (MSSD < 0.1 d). An untrained network
finds none; a break anywhere in the chain (targets, frames, normalisation, the zoom, RANSAC)
finds none either — measured: 3 of 6 within 0.05 d. (experiments/positive_control.sh is the
slow variant: held-out images of an easy distribution.)
"""

import pytest

from ncf.config import TrainConfig, ZoomSampleConfig
from ncf.datasets.examples import InstanceSet
from ncf.methods.registry import load_estimator
from ncf.training.loop import train
from ncf.training.validation import pose_recall


@pytest.mark.slow
def test_the_zoom_pipeline_learns_the_poses_it_trains_on(toy_root, tmp_path):
    samples = ZoomSampleConfig(near_surface=1500, in_sphere=200, in_ball=300, inside=400,
                               outside=400, per_view=256)  # fmt: skip
    train(TrainConfig(str(toy_root), "test", (1, 2), str(tmp_path / "run"), preset="zoom-tiny",
                      steps=300, batch_size=6, lr=3e-3, optimizer="adam", augment=False,
                      jitter_shift=0.0, jitter_scale=0.0, zoom_samples=samples,
                      checkpoint_every=300, log_every=100))  # fmt: skip
    estimator = load_estimator(tmp_path / "run", device="cpu")
    data = InstanceSet(toy_root, "test", (1, 2), augment_images=False)
    assert len(data) == 6
    assert pose_recall(estimator, data, len(data)) >= 0.5
