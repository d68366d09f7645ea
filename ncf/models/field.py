"""f_NCF and the full-image NCF network: pixel-aligned features + normalised depth → (SDF,
coordinates).

As the paper (docs/design.md, "The method"): a query point x (camera frame of the reference
camera, mm) is projected to π(x); F is sampled there bilinearly (grid_sample, zero padding,
align_corners=False: u → 2u/W − 1, the pixel-centre convention); the depth input is
‖x‖ / ‖(u − W/2, v − H/2, f)‖ (= z/f). Points that project outside the image get no
correspondence and the SDF of "far outside".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import CameraConfig, FieldConfig, InferenceConfig, LossConfig, ModelConfig
from ncf.models.pyramid import image_encoder


@dataclass
class FieldOutput:
    """Per query point: sdf (B, N) in mm (sign negative inside), coords (B, N, 3) normalised
    object coordinates, inside (B, N) bool — whether the point projects into the image; near
    (B, N) the near-surface head's logit of P(|s| < δ), None without one."""

    sdf: torch.Tensor
    coords: torch.Tensor
    inside: torch.Tensor
    near: torch.Tensor | None = None

    def float(self) -> FieldOutput:
        """The same output in float32 (the loss's precision under autocast)."""
        near = None if self.near is None else self.near.float()
        return FieldOutput(self.sdf.float(), self.coords.float(), self.inside, near)

    def gated_sdf(self, far_mm: float, near_probability: float = 0.5,
                  head_alone_delta: float | None = None) -> torch.Tensor:  # fmt: skip
        """sdf, pushed to ±``far_mm`` (its own sign) where the near-surface head says the point
        is not near the surface (P(|s| < δ) ≤ ``near_probability``): what inference selects
        correspondences and draws surfaces from. Without a head, sdf itself. With
        ``head_alone_delta`` (δ, mm) the head alone decides: where it says near, sdf is also
        clamped just inside ±δ (its sign kept), so that the test |s| < δ passes there."""
        if self.near is None:
            return self.sdf
        far = torch.where(self.sdf < 0, -far_mm, far_mm).to(self.sdf.dtype)
        near = self.sdf
        if head_alone_delta is not None:
            inner = head_alone_delta * (1.0 - HEAD_ALONE_MARGIN)
            near = self.sdf.clamp(-inner, inner)
        return torch.where(self.near > math.log(near_probability / (1.0 - near_probability)),
                           near, far)  # fmt: skip

    def correspondence_sdf(self, loss: LossConfig, inference: InferenceConfig) -> torch.Tensor:
        """:meth:`gated_sdf` as the inference settings ask for it (``near_probability``,
        ``near_test``), with the run's δ (``sdf_clamp``) and far value (``sdf_scale``)."""
        head_alone = loss.sdf_clamp if inference.near_test == "head" else None
        return self.gated_sdf(loss.sdf_scale, inference.near_probability, head_alone)


HEAD_ALONE_MARGIN = 2.0**-6
"""How far inside ±δ (a share of δ) the head alone puts its near points: still below δ after
rounding to bfloat16 (8 significant bits), the precision the field may run at."""


def field_channels(loss: LossConfig) -> int:
    """Outputs per object: the SDF, 3 coordinates and, with ``near_weight`` > 0, the
    near-surface logit."""
    return 5 if loss.near_weight > 0 else 4


def field_output(out: torch.Tensor, inside: torch.Tensor, sdf_scale: float) -> FieldOutput:
    """A :class:`FieldOutput` from raw outputs (B, 4 or 5, N): the SDF through tanh × sdf_scale,
    the coordinates, the near-surface logit if there is a fifth channel. Outside the image nothing
    is known: "far outside" (the official code does so too), and not near the surface."""
    sdf = torch.tanh(out[:, 0]) * sdf_scale
    sdf = torch.where(inside, sdf, torch.full_like(sdf, sdf_scale))
    near = None
    if out.shape[1] > 4:
        near = torch.where(inside, out[:, 4], torch.full_like(out[:, 4], -OUTSIDE_LOGIT))
    return FieldOutput(sdf=sdf, coords=out[:, 1:4].transpose(1, 2), inside=inside, near=near)


OUTPUT_INIT_SCALE = 0.01
OUTSIDE_LOGIT = 20.0
"""The near-surface logit of a point outside the image, negated: P ≈ 2e-9."""


class CorrespondenceField(nn.Module):
    """PIFu's SurfaceClassifier: (B, D, N) → (B, out_channels, N) raw outputs; 1×1 convolutions
    with the input concatenated again before every layer but the first, LeakyReLU after all but
    the last. f_NCF: D = C + 1 (features + depth), 4 outputs; f_BL: D = C, 5 outputs."""

    def __init__(self, in_channels: int, cfg: FieldConfig, out_channels: int = 4) -> None:
        super().__init__()
        widths = [in_channels, *cfg.hidden, out_channels]
        self.layers = nn.ModuleList(
            nn.Conv1d(widths[i] + (in_channels if i > 0 else 0), widths[i + 1], 1)
            for i in range(len(widths) - 1)
        )
        self.slope = cfg.leaky_slope
        # Start near s = 0 and y = the box centre: with the default init tanh saturates for
        # most points, beyond the δ = 5 mm clamp of the loss, where the paper's clamped L1 gives
        # no gradient (README, "Deviations from the paper").
        with torch.no_grad():
            self.layers[-1].weight.mul_(OUTPUT_INIT_SCALE)
            self.layers[-1].bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # The 1×1 convolutions run as matmuls on (B, N, D), and layer(cat([y, x])) as
        # W_y·y + W_x·x without building the concatenation: the same numbers, ~4× faster in
        # bf16 on CPU (oneDNN's conv1d path does not use AMX; bench/estimate.py).
        xt = x.transpose(1, 2)
        device = x.device.type
        if torch.is_autocast_enabled(device) and x.dtype == torch.float32:
            # Cast once for all the layers: autocast would cast the strided float32 input again
            # in each of them (and their gradients back): 15 copies, a quarter of a zoom step.
            xt = xt.to(torch.get_autocast_dtype(device)).contiguous()
        width = xt.shape[-1]
        y = xt
        for i, layer in enumerate(self.layers):
            weight = layer.weight[..., 0]
            if i == 0:
                y = F.linear(y, weight, layer.bias)
            else:
                y = F.linear(y, weight[:, :-width], layer.bias) + F.linear(xt, weight[:, -width:])
            if i < len(self.layers) - 1:
                y = F.leaky_relu(y, self.slope)
        return y.transpose(1, 2)


def project_reference(pts_cam: torch.Tensor, camera: CameraConfig) -> torch.Tensor:
    """(B, N, 2) pixel coordinates in the reference camera (principal point at the centre)."""
    z = pts_cam[..., 2:3].clamp_min(1e-6)
    centre = pts_cam.new_tensor([camera.width / 2.0, camera.height / 2.0])
    return camera.focal * pts_cam[..., :2] / z + centre


def normalized_depth(pts_cam: torch.Tensor, uv: torch.Tensor, camera: CameraConfig) -> torch.Tensor:
    """(B, N): ‖x‖ / ‖(u − W/2, v − H/2, f)‖, the depth input of the field (≈ z / f)."""
    centre = uv.new_tensor([camera.width / 2.0, camera.height / 2.0])
    ray = torch.cat([uv - centre, torch.full_like(uv[..., :1], camera.focal)], dim=-1)
    return pts_cam.norm(dim=-1) / ray.norm(dim=-1)


def sample_features(
    maps: torch.Tensor, uv: torch.Tensor, size: tuple[int, int]
) -> torch.Tensor:
    """Bilinear samples (B, C, N) of maps (B, C, h, w) at pixel coordinates uv (B, N, 2) of a
    ``size`` = (width, height) image (pixel-centre convention: u → 2u/W − 1, zero padding)."""
    width, height = size
    grid = torch.stack([2.0 * uv[..., 0] / width - 1.0, 2.0 * uv[..., 1] / height - 1.0], -1)
    return F.grid_sample(maps, grid[:, :, None, :], align_corners=False, padding_mode="zeros")[
        ..., 0
    ]


def in_image(uv: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """(B, N) bool: uv (B, N, 2) lies in [0, W) × [0, H)."""
    width, height = size
    return (uv[..., 0] >= 0) & (uv[..., 0] < width) & (uv[..., 1] >= 0) & (uv[..., 1] < height)


def select_object(out: torch.Tensor, obj: torch.Tensor, channels: int) -> torch.Tensor:
    """(B, channels, N) of a multi-object head's output (B, K · channels, N): each example's
    own object's ``channels`` (obj (B,) indices in 0..K−1)."""
    batch, _, n = out.shape
    out = out.view(batch, -1, channels, n)
    return out[torch.arange(batch, device=out.device), obj]


class NCF(nn.Module):
    """The network: image (B, 3, H, W) in [-1, 1] and query points (B, N, 3) mm in the reference
    camera → one :class:`FieldOutput` per hourglass stack (all supervised; the last one is used
    at test time)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = image_encoder(cfg.encoder)
        self.field = CorrespondenceField(cfg.encoder.channels + 1, cfg.field,
                                         out_channels=field_channels(cfg.loss))  # fmt: skip

    def query(self, maps: torch.Tensor, pts_cam: torch.Tensor) -> FieldOutput:
        """The field on one feature map (B, C, h, w) at query points (B, N, 3)."""
        camera = self.cfg.camera
        uv = project_reference(pts_cam, camera)
        size = (camera.width, camera.height)
        inside = (pts_cam[..., 2] > 0) & in_image(uv, size)
        features = sample_features(maps, uv, size)
        depth = normalized_depth(pts_cam, uv, camera)
        field_cfg = self.cfg.field
        if field_cfg.depth_unit_mm > 0:
            depth = (depth * camera.focal - field_cfg.depth_centre_mm) / field_cfg.depth_unit_mm
        depth = depth[:, None, :].to(features.dtype)
        out = self.field(torch.cat([features, depth], dim=1))
        return field_output(out, inside, self.cfg.loss.sdf_scale)

    def forward(self, image: torch.Tensor, pts_cam: torch.Tensor) -> list[FieldOutput]:
        return [self.query(maps, pts_cam) for maps in self.encoder(image)]
