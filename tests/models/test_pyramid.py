"""ImageNet features for the detector: shapes, frozen batch-norm statistics, and a training run
that starts from the weights file (a stand-in here: the real one is fetched by `ncf pretrained`)."""

import pytest
import torch
from safetensors.torch import load_file, save_file

from ncf.config import TrainConfig, preset
from ncf.errors import DataError
from ncf.models.detector import Detector
from ncf.models.efficientnet import EfficientNetLite0
from ncf.models.pretrained import pretrained_path
from ncf.models.pyramid import LiteFeaturePyramid, start_from_imagenet
from ncf.training.loop import train


@pytest.mark.parametrize(("height", "width"), [(144, 192), (100, 130)])
def test_the_pyramid_gives_one_map_at_stride_four(height, width):
    net = LiteFeaturePyramid(channels=32, groups=8).eval()
    (features,) = net(torch.zeros(2, 3, height, width))
    assert features.shape == (2, 32, -(-height // 4), -(-width // 4))


@pytest.mark.parametrize("call_train", [True, False])
def test_the_backbones_batch_norm_statistics_stay_frozen_while_it_trains(call_train):
    net = LiteFeaturePyramid(channels=16, groups=8)
    if call_train:
        net.eval().train()
    norm = net.backbone._bn0
    before = norm.running_mean.clone()
    net(torch.randn(2, 3, 64, 64))
    assert torch.equal(norm.running_mean, before) and not norm.training
    assert norm.weight.requires_grad  # its scale and shift still learn
    assert net.smooth.training


def _fake_imagenet_weights() -> dict[str, torch.Tensor]:
    torch.manual_seed(3)
    state = EfficientNetLite0().state_dict()
    path = pretrained_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in state.items()}, str(path))
    return state


def test_a_new_detector_starts_from_the_imagenet_weights_and_a_missing_file_is_one_error(
    toy_root, tmp_path
):
    cfg = TrainConfig(str(toy_root), "test", (1, 2), str(tmp_path / "run"), method="detector",
                      preset="detector-lite0", steps=1, batch_size=2, lr=1e-12,
                      optimizer="adam", checkpoint_every=1)  # fmt: skip
    path = pretrained_path()
    path.unlink(missing_ok=True)
    with pytest.raises(DataError, match="ncf pretrained"):
        train(cfg)
    assert not (tmp_path / "run").exists()  # refused before anything was written
    state = _fake_imagenet_weights()
    try:
        train(cfg)
        weights = load_file(str(tmp_path / "run" / "weights.safetensors"))
    finally:
        path.unlink()
    for key in ("_conv_stem.weight", "_blocks.10._depthwise_conv.weight", "_bn0.running_var"):
        assert torch.allclose(weights[f"encoder.backbone.{key}"], state[key], atol=1e-6), key
    assert not any(k.startswith("encoder.backbone._fc") for k in weights)


def test_every_preset_is_a_choice_of_the_command_line():
    from typing import get_args

    from ncf.config import PRESETS, PresetName

    assert set(get_args(PresetName)) == set(PRESETS)


@pytest.mark.parametrize("name", ["detector-lite0", "zoom-lite0"])
def test_the_lite0_presets_put_the_pyramid_where_the_hourglass_was(name):
    from ncf.methods.registry import method_of

    cfg = preset(name)
    method = "detector" if cfg.detector is not None else "ncf"
    net = method_of(method, cfg).network(cfg, 2)
    assert isinstance(net.encoder, LiteFeaturePyramid)
    assert cfg.encoder.channels == 64


def test_networks_without_imagenet_features_are_left_alone():
    detector = Detector(preset("detector-tiny"), 2)
    before = {k: v.clone() for k, v in detector.state_dict().items()}
    assert not start_from_imagenet(detector)
    assert all(torch.equal(v, before[k]) for k, v in detector.state_dict().items())


def test_ncf_train_with_a_lite0_preset_and_no_weights_is_one_line_naming_the_command(
    toy_root, tmp_path
):
    from typer.testing import CliRunner

    from ncf.app.cli import app

    pretrained_path().unlink(missing_ok=True)
    out = tmp_path / "run"
    result = CliRunner().invoke(app, [
        "train", "--dataset", str(toy_root), "--split", "test", "--obj-ids", "1", "--out",
        str(out), "--method", "ncf", "--preset", "zoom-lite0", "--steps", "1",
    ])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert "ncf pretrained" in result.output and "Traceback" not in result.output
    assert not out.exists()


def _relative_gap(a: torch.Tensor, b: torch.Tensor) -> float:
    """max |a − b| over max |b| (a random backbone's maps are ~1e-9 deep in the network)."""
    a, b = a.detach(), b.detach()
    return float((a - b).abs().max() / b.abs().max())


def _channels_first_stages(backbone: EfficientNetLite0, image: torch.Tensor):
    """The backbone as it ran before backbone_stages: under the caller's autocast, on
    channels-first maps."""
    from ncf.models.pyramid import STAGES

    stages = backbone.features(image)
    return [stages[i] for i in STAGES]


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_the_cpu_backbone_runs_in_float32_on_channels_last_maps_whatever_the_autocast(precision):
    from ncf.models.pyramid import backbone_stages

    torch.manual_seed(0)
    net = LiteFeaturePyramid(channels=16, groups=8)
    image = torch.randn(2, 3, 64, 48)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"):
        ours = backbone_stages(net.backbone, image)
    reference = _channels_first_stages(net.backbone, image)  # float32, no autocast
    for mine, theirs in zip(ours, reference, strict=True):
        assert mine.dtype == torch.float32 and mine.is_contiguous()
        assert _relative_gap(mine, theirs) < 1e-5
    # bfloat16 channels-first (the old path under autocast) is a different computation: its
    # maps differ from float32's by bfloat16's rounding, far above the gap above
    with torch.autocast("cpu", dtype=torch.bfloat16):
        rounded = _channels_first_stages(net.backbone, image)[-1].float()
    assert _relative_gap(rounded, reference[-1]) > 1e-3


def test_the_channels_last_backbone_gives_float32_channels_first_gradients():
    from ncf.models.pyramid import backbone_stages

    torch.manual_seed(1)
    image = torch.randn(2, 3, 64, 64)
    grads = []
    for stages_of in (backbone_stages, _channels_first_stages):
        torch.manual_seed(0)  # the same network twice
        net = LiteFeaturePyramid(channels=16, groups=8)
        torch.manual_seed(2)
        weights = [torch.randn(s.shape) for s in _channels_first_stages(net.backbone, image)]
        net.zero_grad()
        stages = stages_of(net.backbone, image)
        sum((s * w).sum() for s, w in zip(stages, weights, strict=True)).backward()
        grads.append({n: p.grad.clone() for n, p in net.backbone.named_parameters()})
        assert all(p.is_contiguous() for p in net.backbone.parameters())  # saves as it is
    ours, reference = grads
    for name, grad in reference.items():
        assert _relative_gap(ours[name], grad) < 1e-4, name
