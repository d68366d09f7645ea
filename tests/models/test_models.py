import dataclasses
import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

import ncf.models.losses as losses
from ncf.config import InferenceConfig, LossConfig, preset
from ncf.geometry import symmetry_transforms
from ncf.models.field import NCF, FieldOutput, normalized_depth, project_reference, sample_features
from ncf.models.hourglass import StackedHourglass
from ncf.models.losses import SymmetricTargets, clamped_l1, ncf_loss, symmetric_huber
from ncf.models.zoom_field import ZoomNCF


def inputs(cfg, batch=2, n=300, seed=0):
    gen = torch.Generator().manual_seed(seed)
    image = torch.rand(batch, 3, cfg.camera.height, cfg.camera.width, generator=gen) * 2 - 1
    pts = torch.randn(batch, n, 3, generator=gen) * 40 + torch.tensor([0.0, 0.0, 600.0])
    return image, pts


@pytest.mark.parametrize("name", ["tiny", "small"])
def test_shapes_per_stack(name):
    cfg = preset(name)
    model = NCF(cfg)
    image, pts = inputs(cfg)
    maps = model.encoder(image)
    assert len(maps) == cfg.encoder.stacks
    assert maps[0].shape == (2, cfg.encoder.channels, cfg.camera.height // 4, cfg.camera.width // 4)
    out = model(image, pts)
    assert out[-1].sdf.shape == (2, 300) and out[-1].coords.shape == (2, 300, 3)
    assert out[-1].sdf.abs().max() <= cfg.loss.sdf_scale


@pytest.mark.parametrize(("name", "size", "channels", "first_width"), [
    ("zoom", 64, 64, 128), ("zoom-large", 64, 128, 256), ("zoom-96", 96, 64, 128),
    ("zoom-96-large", 96, 128, 256), ("zoom-tiny", 32, 32, 64)])  # fmt: skip
def test_zoom_presets_see_their_zoom_through_their_widths(name, size, channels, first_width):
    cfg = preset(name)
    assert cfg.image_size == (size, size)
    model = ZoomNCF(cfg, num_objects=2)
    maps = model.encoder(torch.zeros(1, 3, size, size))
    assert maps[-1].shape == (1, channels, size // 4, size // 4)
    assert (model.field.layers[0].in_channels, model.field.layers[0].out_channels) == (
        channels + 2, first_width)
    uv = torch.full((1, 5, 2), size / 2)
    out = model(torch.zeros(1, 3, size, size), uv, torch.zeros(1, 5), torch.ones(1),
                torch.tensor([1]))[-1]  # fmt: skip
    assert out.sdf.shape == (1, 5) and out.coords.shape == (1, 5, 3)


def test_paper_preset_has_the_papers_layer_sizes():
    cfg = preset("paper")
    model = NCF(cfg)
    widths = [(layer.in_channels, layer.out_channels) for layer in model.field.layers]
    assert widths == [(257, 1024), (1281, 512), (769, 256), (513, 128), (385, 4)]
    assert len(model.encoder.hourglasses) == 4 and cfg.encoder.channels == 256
    assert isinstance(model.encoder, StackedHourglass)


def test_gradients_reach_every_parameter():
    cfg = preset("tiny")
    model = NCF(cfg)
    image, pts = inputs(cfg)
    out = model(image, pts)
    sum(o.sdf.sum() + o.coords.sum() for o in out).backward()
    missing = [
        n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0
    ]
    assert not missing


def test_projection_sampling_and_depth_input_follow_the_pixel_convention():
    cfg = preset("tiny").camera
    pts = torch.tensor([[[0.0, 0.0, 500.0], [10.0, -20.0, 1000.0]]])
    uv = project_reference(pts, cfg)
    torch.testing.assert_close(uv[0, 0], torch.tensor([80.0, 60.0]))
    # The depth input is z / f for any point.
    torch.testing.assert_close(normalized_depth(pts, uv, cfg), pts[..., 2] / cfg.focal)
    # A map whose value is the pixel's column index is sampled back exactly at pixel centres.
    w, h = cfg.width, cfg.height
    columns = torch.arange(w, dtype=torch.float32).expand(1, 1, h, w)
    centres = torch.tensor([[[10.5, 3.5], [99.5, 70.5]]])
    torch.testing.assert_close(
        sample_features(columns, centres, (cfg.width, cfg.height))[0, 0], torch.tensor([10.0, 99.0])
    )


def test_points_outside_the_image_are_far_outside():
    cfg = preset("tiny")
    model = NCF(cfg)
    image, _ = inputs(cfg, batch=1)
    pts = torch.tensor([[[0.0, 0.0, 600.0], [5000.0, 0.0, 600.0], [0.0, 0.0, -100.0]]])
    out = model(image, pts)[-1]
    assert out.inside.tolist() == [[True, False, False]]
    assert out.sdf[0, 1] == cfg.loss.sdf_scale and out.sdf[0, 2] == cfg.loss.sdf_scale


def test_loss_equals_a_hand_computed_value():
    cfg = LossConfig(sdf_clamp=5.0, sdf_scale=50.0, huber_delta=0.1)
    coords_gt = torch.tensor([[[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]])  # (1, N=2, 3)
    pred = FieldOutput(
        sdf=torch.tensor([[1.0, 30.0]]),  # mm
        coords=torch.tensor([[[0.05, 0.0, 0.0], [0.0, 0.0, 0.0]]]),
        inside=torch.tensor([[True, True]]),
    )
    sdf_gt = torch.tensor([[2.0, 40.0]])  # only point 0 is near the surface (|2| < 5)
    eye = torch.eye(3)[None]
    terms = ncf_loss(
        [pred], sdf_gt, SymmetricTargets.of_transforms(coords_gt, eye, torch.zeros(1, 3)), cfg
    )
    huber = 0.5 * 0.05**2  # |0.05| < δ_H = 0.1: quadratic
    assert terms.coords.item() == pytest.approx(huber / 2)  # (1/N) Σ over N = 2 points
    # SDF: point 0 |1/50 − 2/50|; point 1 both clamped to 5/50 → 0.
    assert terms.sdf.item() == pytest.approx((1.0 / 50) / 2)
    assert terms.total.item() == pytest.approx(huber / 2 + 0.01)


def test_sdf_loss_has_a_gradient_where_the_clamped_form_is_dead():
    clamp = 0.1
    target = torch.tensor([-0.1, -0.1, 0.1, 0.1, 0.03, 0.03])  # already clamped
    pred = torch.tensor([0.8, -0.5, -0.3, 0.6, 0.05, 0.7], requires_grad=True)
    loss = clamped_l1(pred, target, clamp)
    # Beyond the clamp on the target's side: 0; inside the clamp: as |clamp(p) − t|.
    expected = torch.tensor([0.9, 0.0, 0.4, 0.0, 0.02, 0.67])
    assert torch.allclose(loss, expected, atol=1e-6)
    loss.sum().backward()
    # Predictions on the wrong side of the clamp are pulled back (the clamped form gives 0).
    assert pred.grad.tolist() == pytest.approx([1.0, 0.0, -1.0, 0.0, 1.0, 1.0])
    paper = (pred.detach().clamp(-clamp, clamp) - target).abs()
    agree = pred.detach().abs() <= clamp
    assert torch.allclose(loss.detach()[agree], paper[agree])


def test_the_min_over_symmetries_forgives_a_symmetric_answer():
    cfg = LossConfig()
    flip = np.diag([1.0, -1.0, -1.0, 1.0]).reshape(16).tolist()  # 180° about x
    R_s, t_s = (
        torch.as_tensor(a, dtype=torch.float32)
        for a in symmetry_transforms({"symmetries_discrete": [flip]})
    )
    gen = torch.Generator().manual_seed(0)
    coords_gt = torch.rand(1, 50, 3, generator=gen) - 0.5
    targets = SymmetricTargets.of_transforms(coords_gt, R_s, t_s)
    torch.testing.assert_close(
        targets.groups[0].targets()[:, 1], coords_gt * torch.tensor([1.0, -1.0, -1.0])
    )
    near = torch.zeros(1, 50)
    flipped = FieldOutput(
        near, targets.groups[0].targets()[:, 1].clone(), torch.ones(1, 50, dtype=torch.bool)
    )
    assert ncf_loss([flipped], near, targets, cfg).coords.item() == pytest.approx(0.0, abs=1e-7)
    no_sym = SymmetricTargets.of_transforms(coords_gt, torch.eye(3)[None], torch.zeros(1, 3))
    assert ncf_loss([flipped], near, no_sym, cfg).coords.item() > 0.01


def test_tiny_preset_overfits_one_batch():
    torch.manual_seed(0)
    cfg = preset("tiny")
    model = NCF(cfg)
    image, pts = inputs(cfg, batch=2, n=400)
    coords_gt = torch.tanh((pts - torch.tensor([0.0, 0.0, 600.0])) / 40.0)  # a smooth field
    sdf_gt = torch.zeros(2, 400)  # everything near the surface
    targets = SymmetricTargets.of_transforms(coords_gt, torch.eye(3)[None], torch.zeros(1, 3))
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)

    def coordinate_error():
        with torch.no_grad():
            return (model(image, pts)[-1].coords - coords_gt).norm(dim=-1).mean().item()

    start = coordinate_error()
    for _ in range(500):
        optimizer.zero_grad()
        ncf_loss(model(image, pts), sdf_gt, targets, cfg.loss).total.backward()
        optimizer.step()
    assert coordinate_error() < start / 10


def can_symmetries() -> tuple[torch.Tensor, torch.Tensor]:
    """A flip about x and a continuous axis off the origin: 2 × 315 transforms."""
    flip = np.diag([1.0, -1.0, -1.0, 1.0]).reshape(16).tolist()
    axis = {"axis": [0.0, 0.0, 1.0], "offset": [3.0, -2.0, 0.0]}
    info = {"symmetries_discrete": [flip], "symmetries_continuous": [axis]}
    return tuple(torch.as_tensor(a, dtype=torch.float32) for a in symmetry_transforms(info))


def against_brute_force(pred: torch.Tensor, coords_gt: torch.Tensor, weight: torch.Tensor):
    """symmetric_huber's loss and gradient for the can's symmetries, the brute-force min's
    (the targets under every symmetry made explicitly) and the per-symmetry costs (B, S)."""
    R, t = can_symmetries()
    pred = pred.detach().requires_grad_(True)
    loss = symmetric_huber(pred, SymmetricTargets.of_transforms(coords_gt, R, t), weight, 0.1)
    (ours,) = torch.autograd.grad(loss, pred)
    explicit = (coords_gt[:, None] - t[None, :, None]) @ R[None]  # (B, S, N, 3): Rᵀ(ȳ − t) rows
    per_sym = F.huber_loss(pred[:, None].expand_as(explicit), explicit, reduction="none",
                           delta=0.1).sum(-1)  # fmt: skip
    per_sym = (per_sym * weight[:, None]).mean(-1)
    brute = per_sym.min(dim=1).values.mean()
    (theirs,) = torch.autograd.grad(brute, pred)
    return (loss.item(), ours), (brute.item(), theirs), per_sym.detach()


def targets_of_symmetry(coords_gt: torch.Tensor, index: int) -> torch.Tensor:
    """(B, N, 3): the GT coordinates under the can's symmetry ``index``."""
    R, t = can_symmetries()
    return (coords_gt - t[index]) @ R[index]


@pytest.mark.parametrize("chunk", [1 << 20, 37 * 40])  # all at once; 37 symmetries per chunk
def test_the_chunked_symmetry_search_is_the_min_over_every_symmetry(monkeypatch, chunk):
    monkeypatch.setattr(losses, "SYMMETRY_CHUNK_ELEMENTS", chunk)
    gen = torch.Generator().manual_seed(0)
    coords_gt = torch.rand(3, 40, 3, generator=gen) * 2 - 1
    weight = (torch.rand(3, 40, generator=gen) < 0.6).float()
    pred = torch.rand(3, 40, 3, generator=gen) * 2 - 1
    pred[0] = targets_of_symmetry(coords_gt, 417)[0] + 0.01 * torch.randn(40, 3, generator=gen)
    (loss, ours), (brute, theirs), per_sym = against_brute_force(pred, coords_gt, weight)
    assert per_sym[0].argmin().item() == 417
    assert loss == pytest.approx(brute, rel=1e-6)
    torch.testing.assert_close(ours, theirs)


def test_the_symmetry_search_ignores_points_of_zero_weight_and_keeps_the_min():
    """The search runs on each example's weighted points only: an example with every point
    weighted, one with none and one with a few give the brute-force min's loss and gradient."""
    gen = torch.Generator().manual_seed(1)
    coords_gt = torch.rand(3, 50, 3, generator=gen) * 2 - 1
    weight = torch.ones(3, 50)
    weight[1] = 0.0
    weight[2, 7:] = 0.0
    pred = targets_of_symmetry(coords_gt, 300) + 0.05 * torch.randn(3, 50, 3, generator=gen)
    (loss, ours), (brute, theirs), _ = against_brute_force(pred, coords_gt, weight)
    assert loss == pytest.approx(brute, rel=1e-6)
    torch.testing.assert_close(ours, theirs)
    assert ours[1].abs().max() == 0 and ours[2, 7:].abs().max() == 0


def test_the_near_surface_head_adds_its_weighted_cross_entropy():
    cfg = LossConfig(sdf_clamp=5.0, sdf_scale=50.0, huber_delta=0.1, near_weight=0.5)
    coords_gt = torch.tensor([[[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]])
    pred = FieldOutput(
        sdf=torch.tensor([[1.0, 30.0]]),
        coords=torch.tensor([[[0.05, 0.0, 0.0], [0.0, 0.0, 0.0]]]),
        inside=torch.tensor([[True, True]]),
        near=torch.tensor([[2.0, 1.0]]),  # logits; the GT: point 0 near (|2| < 5), point 1 not
    )
    targets = SymmetricTargets.of_transforms(coords_gt, torch.eye(3)[None], torch.zeros(1, 3))
    terms = ncf_loss([pred], torch.tensor([[2.0, 40.0]]), targets, cfg)
    bce = (math.log(1 + math.exp(-2.0)) + math.log(1 + math.exp(1.0))) / 2
    assert terms.sdf.item() == pytest.approx(0.01)
    assert terms.total.item() == pytest.approx(terms.coords.item() + 0.01 + 0.5 * bce)
    # Without a weight the head is not trained (and without a head nothing changes).
    off = ncf_loss([pred], torch.tensor([[2.0, 40.0]]), targets, LossConfig())
    assert off.total.item() == pytest.approx(off.coords.item() + off.sdf.item())
    # The head's own δ, 1 mm: point 0 (|2| mm) is not near for the head any more; the
    # coordinates (supervised within the SDF's δ) and the SDF term do not change.
    tight = ncf_loss([pred], torch.tensor([[2.0, 40.0]]), targets,
                     dataclasses.replace(cfg, near_delta=1.0))  # fmt: skip
    bce_tight = (math.log(1 + math.exp(2.0)) + math.log(1 + math.exp(1.0))) / 2
    assert tight.coords.item() == pytest.approx(terms.coords.item())
    assert tight.total.item() == pytest.approx(terms.coords.item() + 0.01 + 0.5 * bce_tight)


def test_a_near_surface_head_adds_one_output_per_object_and_gates_the_sdf():
    cfg = preset("zoom-tiny")
    with_head = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, near_weight=0.1))
    plain, headed = ZoomNCF(cfg, num_objects=3), ZoomNCF(with_head, num_objects=3)
    assert plain.field.layers[-1].out_channels == 12
    assert headed.field.layers[-1].out_channels == 15
    image = torch.zeros(2, 3, 32, 32)
    uv = torch.tensor([[[16.0, 16.0], [40.0, 16.0]]]).expand(2, -1, -1)  # the second is outside
    args = (image, uv, torch.zeros(2, 2), torch.full((2,), 2.5), torch.tensor([0, 2]))
    assert plain(*args)[-1].near is None
    out = headed(*args)[-1]
    assert out.near.shape == (2, 2) and (out.near[:, 1] < -10).all()  # outside: not near
    sdf = torch.tensor([[-1.0, 2.0, 3.0]])
    gated = FieldOutput(sdf, torch.zeros(1, 3, 3), torch.ones(1, 3, dtype=torch.bool),
                        near=torch.tensor([[-0.5, -3.0, 4.0]]))  # fmt: skip
    assert gated.gated_sdf(50.0).tolist() == [[-50.0, 50.0, 3.0]]  # far, keeping the sign
    # P = σ(logit): σ(−0.5) ≈ 0.38, σ(−3) ≈ 0.047, σ(4) ≈ 0.982
    assert gated.gated_sdf(50.0, near_probability=0.3).tolist() == [[-1.0, 50.0, 3.0]]
    assert gated.gated_sdf(50.0, near_probability=0.99).tolist() == [[-50.0, 50.0, 50.0]]
    assert FieldOutput(sdf, None, None).gated_sdf(50.0) is sdf


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
def test_the_head_alone_makes_correspondences_of_its_near_points_whatever_the_sdf(dtype):
    delta = LossConfig().sdf_clamp  # 5 mm
    sdf = torch.tensor([[-30.0, -2.0, 4.9, 30.0, 3.0]], dtype=dtype)
    out = FieldOutput(sdf, torch.zeros(1, 5, 3), torch.ones(1, 5, dtype=torch.bool),
                      near=torch.tensor([[2.0, 2.0, 2.0, 2.0, -2.0]], dtype=dtype))  # fmt: skip
    loss = LossConfig(near_weight=0.1)
    both = out.correspondence_sdf(loss, InferenceConfig()).float()
    alone = out.correspondence_sdf(loss, InferenceConfig(near_test="head")).float()
    far = loss.sdf_scale
    assert both[0, [0, 3, 4]].tolist() == [-30.0, 30.0, far]  # the head's "far" only at the last
    assert (both.abs() < delta).tolist() == [[False, True, True, False, False]]
    # the head alone: its near points pass |s| < δ, their sign kept, ŝ inside δ untouched
    assert (alone.abs() < delta).tolist() == [[True, True, True, True, False]]
    assert alone[0, 0] < 0 < alone[0, 3] and alone[0, 3] > delta * 0.95
    assert alone[0, 1:3].tolist() == both[0, 1:3].tolist() and alone[0, 4] == far
