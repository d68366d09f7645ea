"""The contract every method follows, and what methods share.

A :class:`Method` says, for training, how to build its dataset, network and loss and how to
measure its errors, and, for inference, how to turn a trained network into a
:class:`ncf.inference.estimate.PoseEstimator`. The training loop, validation, split estimation,
pictures and the demo use only this contract; ``ncf.methods.registry.METHODS`` names the methods.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Protocol

import numpy as np
import torch

from ncf.bop.detections import Detection
from ncf.config import InferenceConfig, ModelConfig, TrainConfig
from ncf.datasets.examples import InstanceSet
from ncf.geometry.mesh import coordinate_normalization
from ncf.geometry.symmetry import symmetry_transforms
from ncf.inference.estimate import EstimateRequest, PoseEstimate, PoseEstimator, no_pose
from ncf.models.losses import LossTerms, SymmetricTargets, SymmetryGroup
from ncf.runs import Run

ErrorsOf = dict[str, list[float]]


class Method(Protocol):
    """One pose estimation method (NCF or a 2D-3D baseline, full-image or zoom mode)."""

    name: str
    zoom: bool
    """True: needs a zoom preset (object-centric); False: a full-image preset."""
    estimates_poses: bool
    """False for the detection stage (its estimator finds boxes, not poses)."""
    multi_object: bool
    """One network for several objects (zoom mode, the detector), or one object per run."""

    def dataset(self, cfg: TrainConfig, split: str, model_cfg: ModelConfig, augment: bool | str,
                seed: int, progress=None) -> InstanceSet:  # fmt: skip
        """The training (or validation) examples of ``split``, augmented as ``augment`` says
        (False, True or a recipe of :mod:`ncf.datasets.augment`); ``progress(done, total)`` is
        told how far a long preparation (e.g. caching query points) has come."""
        ...

    def prepare(self, model_cfg: ModelConfig, dataset: InstanceSet, cfg: TrainConfig
                ) -> ModelConfig:  # fmt: skip
        """The model config the run trains with, given its data (e.g. the depth standardisation
        of full-image NCF); the dataset is told too."""
        ...

    def collate(self, items: list[dict]):
        """A batch of dataset items (a dataclass with ``to(device)``)."""
        ...

    def network(self, model_cfg: ModelConfig, num_objects: int) -> torch.nn.Module: ...

    def loss(self, net: torch.nn.Module, batch, targets: Targets, model_cfg: ModelConfig,
             precision: str) -> LossTerms:  # fmt: skip
        """Forward (bf16 autocast when asked) and the loss in fp32."""
        ...

    def errors(self, model: torch.nn.Module, batch, targets: Targets, model_cfg: ModelConfig
               ) -> ErrorsOf:  # fmt: skip
        """Per example, last stack: ``coord_error_mm`` (symmetry-aware) and the method's second
        error (``sdf_error_mm`` or ``mask_error``)."""
        ...

    def estimator(self, model: torch.nn.Module, run: Run, device: torch.device,
                  config: InferenceConfig, channels_last: bool = True,
                  ) -> PoseEstimator:  # fmt: skip
        """The run's network as a pose estimator."""
        ...


class Targets:
    """Normalised GT object coordinates under every symmetry of each example's object, for
    batches that mix objects (grouped by object: see
    :class:`ncf.models.losses.SymmetricTargets`)."""

    def __init__(self, centres: np.ndarray, halves: np.ndarray,
                 symmetries: list[tuple[np.ndarray, np.ndarray]], device: torch.device,
                 ) -> None:  # fmt: skip
        def tensor(a) -> torch.Tensor:
            return torch.as_tensor(np.asarray(a), dtype=torch.float32, device=device)

        self.R = [tensor(R) for R, _ in symmetries]  # per object (S_k, 3, 3)
        self.t = [tensor(t) for _, t in symmetries]  # per object (S_k, 3)
        self.centre, self.half = tensor(centres), tensor(halves)  # (K, 3)

    @classmethod
    def of(cls, dataset: InstanceSet, device: torch.device) -> Targets:
        norms = [coordinate_normalization(o.mesh.vertices) for o in dataset.objects]
        syms = [symmetry_transforms(o.info) for o in dataset.objects]
        return cls(np.stack([c for c, _ in norms]), np.stack([h for _, h in norms]), syms, device)

    def groups(self, coords_mm: torch.Tensor, obj: torch.Tensor, normalised: bool = True,
               ) -> SymmetricTargets:  # fmt: skip
        """GT coordinates coords_mm (B, N, 3) of objects obj (B,) under every symmetry,
        ȳ^S = R_Sᵀ(ȳ − t_S), grouped by object: normalised ((ȳ^S − centre) / half, folded into
        each group's affine maps) or in mm."""
        groups = []
        for k in torch.unique(obj).tolist():
            index = torch.nonzero(obj == k).flatten()
            group = SymmetryGroup.of_transforms(index, coords_mm[index], self.R[k], self.t[k])
            if normalised:
                A, b = group.A / self.half[k], (group.b - self.centre[k]) / self.half[k]
                group = SymmetryGroup(index, group.coords, A, b)
            groups.append(group)
        return SymmetricTargets(groups, len(obj))

    def __call__(self, coords_mm: torch.Tensor, obj: torch.Tensor) -> SymmetricTargets:
        """Normalised targets of coords_mm (B, N, 3) for objects obj (B,), grouped."""
        return self.groups(coords_mm, obj)

    def to_mm(self, coords: torch.Tensor, obj: torch.Tensor) -> torch.Tensor:
        """(B, N, 3) normalised predictions → mm."""
        return coords * self.half[obj][:, None] + self.centre[obj][:, None]


def _mean_distance(pred: torch.Tensor, w: torch.Tensor, sym: torch.Tensor) -> torch.Tensor:
    """(b, s): Σ_i w_i ‖pred_i − sym_i‖ of pred (b, N, 3) against sym (b, s, N, 3)."""
    return torch.einsum("bsn,bn->bs", (pred[:, None] - sym).norm(dim=-1), w)


def coordinate_error(pred_norm: torch.Tensor, coords_mm: torch.Tensor, obj: torch.Tensor,
                     weight: torch.Tensor, targets: Targets) -> list[float]:  # fmt: skip
    """Per example: mean ‖ŷ − ȳ^S‖ (mm) over the points with ``weight`` (B, N), for the best
    symmetry S."""
    pred_mm = targets.to_mm(pred_norm.float(), obj)
    errors = torch.zeros(len(obj))
    for group in targets.groups(coords_mm, obj, normalised=False).groups:
        pred, w = pred_mm[group.index], weight[group.index].float()
        w = w / w.sum(-1, keepdim=True).clamp_min(1)
        chosen = group.chosen(group.best(partial(_mean_distance, pred, w)))
        errors[group.index.cpu()] = ((pred - chosen).norm(dim=-1) * w).sum(-1).cpu()
    return errors.tolist()


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` computes bf16 matmuls natively: CUDA with bf16 support, a CPU with AMX
    tiles or AVX-512 BF16 (elsewhere oneDNN emulates bf16, several times slower than fp32)."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())


def resolve_precision(precision: str, device: torch.device) -> str:
    """``auto`` → bf16 where :func:`native_bf16`, else fp32; fp32 and bf16 as given."""
    if precision == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    return precision


def autocast(device: torch.device, precision: str):
    """bf16 autocast on ``device`` when ``precision`` resolves to bf16 (a no-op context
    otherwise)."""
    enabled = resolve_precision(precision, device) == "bf16"
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=enabled)


class NetworkEstimator:
    """What the estimators of all methods share: the network in eval mode on its device
    (channels_last on CPU: oneDNN's fast convolution layout), the run, the inference config
    and each object's coordinate normalisation."""

    def __init__(self, model: torch.nn.Module, run: Run, device: torch.device,
                 config: InferenceConfig, channels_last: bool = True) -> None:  # fmt: skip
        # channels_last is off when the model is borrowed from a training loop (validation).
        self.model = model.eval().to(device)
        if channels_last:
            self.model = self.model.to(memory_format=torch.channels_last)
        self.memory_format = torch.channels_last if channels_last else torch.contiguous_format
        self.cfg: ModelConfig = run.model
        self.run, self.device, self.config = run, device, config
        self.index = {obj_id: k for k, obj_id in enumerate(run.obj_ids)}

    @property
    def obj_ids(self) -> tuple[int, ...]:
        return self.run.obj_ids

    def estimate(
        self,
        rgb: np.ndarray,
        K: np.ndarray,
        obj_id: int,
        *,
        depth_range: tuple[float, float] | None = None,
        boxes: Sequence[Detection] = (),
        max_instances: int = 1,
        return_correspondences: bool = False,
        **options,
    ) -> list[PoseEstimate]:
        """See :class:`ncf.inference.estimate.PoseEstimator`: an object the run does not know
        gives one estimate with a reason; method-specific ``options`` (e.g. full-image NCF's
        ``around``) go to :meth:`estimate_known`."""
        if obj_id not in self.index:
            return [no_pose(f"obj_id {obj_id} is not an object of this run")]
        request = EstimateRequest(depth_range, tuple(boxes), max_instances,
                                  return_correspondences)  # fmt: skip
        return self.estimate_known(rgb, np.asarray(K, np.float64), obj_id, request, **options)

    def estimate_known(self, rgb: np.ndarray, K: np.ndarray, obj_id: int,
                       request: EstimateRequest, **options) -> list[PoseEstimate]:  # fmt: skip
        raise NotImplementedError

    def normalization(self, obj_id: int) -> tuple[np.ndarray, np.ndarray]:
        """(centre (3,), half (3,)) mm of ``obj_id``'s predicted coordinates."""
        obj = self.run.objects[obj_id]
        return np.asarray(obj.coord_centre), np.asarray(obj.coord_half)

    def autocast(self):
        return autocast(self.device, self.config.precision)

    def image_batch(self, image: np.ndarray) -> torch.Tensor:
        """(1, 3, H, W) on the device in the network's memory format, from (3, H, W)."""
        tensor = torch.from_numpy(image)[None].to(self.device)
        return tensor.contiguous(memory_format=self.memory_format)

    def synchronize(self) -> None:
        """Wait for the device (for honest timings)."""
        if self.device.type == "cuda":
            torch.cuda.synchronize()


def chunked(fn: Callable[[slice], tuple], count: int, chunk: int) -> list[tuple]:
    """fn(slice) for consecutive slices of ``count`` items, ``chunk`` at a time."""
    return [fn(slice(start, min(start + chunk, count))) for start in range(0, count, chunk)]
