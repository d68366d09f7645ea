"""The training step's fast paths compute what the plain PyTorch forms compute."""

import pytest
import torch
import torch.nn.functional as F

from ncf.config import FieldConfig
from ncf.models.field import CorrespondenceField
from ncf.models.hourglass import avg_pool_half, bicubic_matrix, halving_matrix, upsample_bicubic


@pytest.mark.parametrize(
    ("size_in", "size_out"),
    [((4, 4), (8, 8)), ((8, 6), (16, 12)), ((5, 7), (9, 3)), ((1, 3), (2, 6))],
)
def test_the_bicubic_matmuls_are_pytorchs_bicubic_interpolation(size_in, size_out):
    torch.manual_seed(0)
    x = torch.randn(2, 3, *size_in, dtype=torch.float64)
    reference = F.interpolate(x, size=size_out, mode="bicubic", align_corners=True)
    rows = bicubic_matrix(size_in[0], size_out[0]).double()
    cols = bicubic_matrix(size_in[1], size_out[1]).double()
    # float64 through the matrices read in float64 (only stored in float32)
    assert torch.allclose(rows @ x @ cols.T, reference, atol=1e-6)
    x32 = x.float().requires_grad_()
    ours = upsample_bicubic(x32, size_out)
    assert ours.dtype == torch.float32
    assert torch.allclose(ours.double(), reference, atol=1e-5)
    weights = torch.randn_like(ours)
    (ours * weights).sum().backward()
    x_ref = x.float().requires_grad_()
    (
        F.interpolate(x_ref, size=size_out, mode="bicubic", align_corners=True) * weights
    ).sum().backward()
    assert torch.allclose(x32.grad, x_ref.grad, atol=1e-5)


def test_the_bicubic_matrix_keeps_constants_and_corners():
    matrix = bicubic_matrix(8, 16)
    assert torch.allclose(matrix.sum(1), torch.ones(16), atol=1e-6)  # a constant stays constant
    # align_corners=True: the first and last outputs are the first and last inputs
    assert torch.allclose(matrix[0], torch.eye(8)[0]) and torch.allclose(
        matrix[-1], torch.eye(8)[-1]
    )


def test_the_bicubic_matmuls_keep_the_inputs_dtype_under_autocast():
    x = torch.randn(2, 4, 4, 4).bfloat16()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        ours = upsample_bicubic(x, (8, 8))
    reference = F.interpolate(x.float(), size=(8, 8), mode="bicubic", align_corners=True)
    assert ours.dtype == torch.bfloat16
    assert torch.allclose(ours.float(), reference, rtol=2**-7, atol=2**-7)


def per_layer_casts(field: CorrespondenceField, x: torch.Tensor) -> torch.Tensor:
    """The field's forward as it was: each layer lets autocast cast the strided input again."""
    xt = x.transpose(1, 2)
    width, y = xt.shape[-1], xt
    for i, layer in enumerate(field.layers):
        weight = layer.weight[..., 0]
        y = (
            F.linear(y, weight, layer.bias)
            if i == 0
            else (F.linear(y, weight[:, :-width], layer.bias) + F.linear(xt, weight[:, -width:]))
        )
        if i < len(field.layers) - 1:
            y = F.leaky_relu(y, field.slope)
    return y.transpose(1, 2)


def test_the_field_casts_its_input_once_to_the_same_numbers():
    torch.manual_seed(0)
    field = CorrespondenceField(10, FieldConfig(hidden=(32, 16, 16)), out_channels=4)
    x = torch.randn(3, 10, 50)
    reference = per_layer_casts(field, x)
    assert torch.equal(field(x), reference)  # no autocast: the path is unchanged
    with torch.autocast("cpu", dtype=torch.bfloat16):
        ours, theirs = field(x), per_layer_casts(field, x)
    # the same casts of the same values; only the matmul kernels' summation order differs
    assert ours.dtype == torch.bfloat16
    assert torch.allclose(
        ours.float(), theirs.float(), rtol=2**-7, atol=2**-7 * theirs.abs().max().item()
    )
    # the input's gradient sums its layers' parts in bfloat16 instead of float32
    grads = []
    for forward in (field, lambda v: per_layer_casts(field, v)):
        leaf = x.clone().requires_grad_()
        with torch.autocast("cpu", dtype=torch.bfloat16):
            forward(leaf).float().square().sum().backward()
        grads.append(leaf.grad)
    assert (grads[0] - grads[1]).norm() < 2**-7 * grads[1].norm()  # bfloat16's rounding


@pytest.mark.parametrize("shape", [(2, 3, 8, 6), (1, 2, 32, 16), (1, 2, 64, 32), (1, 2, 66, 4)])
def test_halving_is_average_pooling(shape):
    torch.manual_seed(0)
    x = torch.randn(*shape, requires_grad=True)
    ours = avg_pool_half(x)
    reference = F.avg_pool2d(x, 2, stride=2)
    assert ours.shape == reference.shape and torch.allclose(ours, reference, atol=1e-6)
    weights = torch.randn_like(ours)
    (grad,) = torch.autograd.grad((ours * weights).sum(), x)
    (grad_reference,) = torch.autograd.grad((reference * weights).sum(), x)
    assert torch.allclose(grad, grad_reference, atol=1e-6)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        half = avg_pool_half(x.detach().bfloat16())
    assert half.dtype == torch.bfloat16
    assert torch.allclose(
        half.float(), F.avg_pool2d(x.detach().bfloat16().float(), 2, stride=2), rtol=2**-8
    )


def test_a_zoom_network_computes_what_pytorchs_kernels_compute(monkeypatch):
    """The whole stacked hourglass of the zoom preset, forward and backward, in float32."""
    import ncf.models.hourglass as hourglass
    from ncf.config import preset

    torch.manual_seed(0)
    encoder = hourglass.StackedHourglass(preset("zoom").encoder)
    image = torch.rand(2, 3, 64, 64) * 2 - 1

    def run():
        encoder.zero_grad()
        maps = encoder(image)[-1]
        (maps * torch.linspace(-1, 1, maps.numel()).view_as(maps)).sum().backward()
        return maps.detach(), encoder.stem[0].weight.grad.clone()

    ours = run()
    monkeypatch.setattr(
        hourglass,
        "upsample_bicubic",
        lambda x, size: F.interpolate(x, size=tuple(size), mode="bicubic", align_corners=True),
    )
    monkeypatch.setattr(hourglass, "avg_pool_half", lambda x: F.avg_pool2d(x, 2, stride=2))
    reference = run()
    for a, b in zip(ours, reference, strict=True):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-5 * b.abs().max().item())


def test_matrices_first_built_in_inference_mode_serve_a_later_training_step():
    bicubic_matrix.cache_clear()
    halving_matrix.cache_clear()
    with torch.inference_mode():
        upsample_bicubic(torch.randn(1, 2, 5, 5), (10, 10))
        avg_pool_half(torch.randn(1, 2, 10, 10))
    x = torch.randn(1, 2, 5, 5, requires_grad=True)
    (avg_pool_half(upsample_bicubic(x, (10, 10))).sum()).backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()
