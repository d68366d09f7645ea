"""Training examples of object-centric (zoomed) NCF, with each instance's query points cached.

Each example is one visible GT instance of one of the dataset's objects. Its image is warped into
a zoom onto the object (:mod:`ncf.geometry.zoom`) whose centre and distance are the GT ones
perturbed as a detector errs (dynamic zoom-in: a lateral shift and a relative depth error), turned
about the zoom axis by a random roll. Query points and their targets (object coordinates, ray
SDF) are computed once per instance in the real camera frame and cached: a zoom only turns the
camera about its centre, so the cached points map into any zoom by a rotation and their ray SDFs
stay exact. A step then costs an image warp and a point rotation per example instead of ray
casting.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from ncf.bop import BopDataset, GroundTruth, images
from ncf.datasets.augment import augment
from ncf.datasets.instances import Example, _visible_examples
from ncf.datasets.queries import PosedModel, surface_points
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh
from ncf.geometry.zoom import Zoom, zoom_on_point


@dataclass(frozen=True)
class ZoomSampleConfig:
    """Cached query points per instance and what a step draws from them; lengths in radii."""

    near_surface: int = 6_000
    surface_sigma_mm: float = 2.5
    in_sphere: int = 1_000
    in_ball: int = 2_000
    ball_radius: float = 3.0
    """Uniform in a ball of this many radii around the centre: covers the zoom's query box."""
    inside: int = 2_000
    outside: int = 2_000
    """Cached per instance: this many candidates inside and outside the model."""
    per_view: int = 1_024
    """Query points per training example, drawn from the cached ones that fall in the zoom."""


@dataclass(frozen=True)
class Jitter:
    """How far a training zoom's centre and distance are from the GT (uniform)."""

    shift: float = 0.15
    """Lateral centre error, up to this many radii in each of x and y."""
    scale: float = 0.10
    """Relative distance error, up to ±this share."""
    roll_deg: float = 180.0
    """Turn about the zoom axis, up to ± this many degrees."""


@dataclass(frozen=True)
class ZoomObject:
    """What the zoom data needs of one object: mesh, bbox centre (3,) and bounding radius, mm."""

    obj_id: int
    mesh: Mesh
    centre: np.ndarray
    radius: float

    @classmethod
    def of(cls, obj_id: int, mesh: Mesh) -> ZoomObject:
        lo, hi = mesh.vertices.min(0), mesh.vertices.max(0)
        centre = (lo + hi) / 2.0
        radius = float(np.linalg.norm(mesh.vertices - centre, axis=1).max())
        return cls(obj_id, mesh, centre, radius)


@dataclass
class CachedSamples:
    """One instance's query points in the real camera frame: pts_cam (P, 3) mm,
    coords_obj (P, 3) mm, sdf (P,) mm (ray SDF, negative inside)."""

    pts_cam: np.ndarray
    coords_obj: np.ndarray
    sdf: np.ndarray


def cache_samples(obj: ZoomObject, gt: GroundTruth, cfg: ZoomSampleConfig,
                  rng: np.random.Generator) -> CachedSamples:  # fmt: skip
    """Query points around one posed instance (near the surface, in the bounding sphere, in a
    larger ball), balanced between inside and outside, with their targets."""
    posed = PosedModel(obj.mesh, gt.cam_R_obj, gt.cam_t_obj)
    centre = gt.cam_R_obj @ obj.centre + gt.cam_t_obj
    near = surface_points(posed.vertices, obj.mesh.faces, cfg.near_surface, rng)
    near += rng.normal(0.0, cfg.surface_sigma_mm, near.shape)

    def ball(n: int, radius: float) -> np.ndarray:
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return centre + d * radius * rng.random((n, 1)) ** (1 / 3)

    candidates = np.concatenate([near, ball(cfg.in_sphere, obj.radius),
                                 ball(cfg.in_ball, cfg.ball_radius * obj.radius)])  # fmt: skip
    inside = posed.inside(candidates)
    inside_idx, outside_idx = np.flatnonzero(inside), np.flatnonzero(~inside)
    keep = np.concatenate([
        rng.choice(inside_idx, cfg.inside, replace=len(inside_idx) < cfg.inside)
        if len(inside_idx) else np.zeros(0, int),
        rng.choice(outside_idx, cfg.outside, replace=len(outside_idx) < cfg.outside),
    ])  # fmt: skip
    pts = candidates[keep]
    sdf = posed.sdf_ray(pts, inside[keep])
    coords = (pts - gt.cam_t_obj) @ gt.cam_R_obj
    sdf = np.where(np.isfinite(sdf), sdf, 1e4)
    return CachedSamples(pts.astype(np.float32), coords.astype(np.float32), sdf.astype(np.float32))


@dataclass
class ZoomBatch:
    """image (B, 3, S, S) in [-1, 1]; uv (B, N, 2) zoom pixels; depth (B, N) zoom-frame depth
    offset in radii; scale (B,) log(distance / radius); coords_mm (B, N, 3) GT object
    coordinates; sdf (B, N) mm; obj (B,) object index; index (B,) example index."""

    image: torch.Tensor
    uv: torch.Tensor
    depth: torch.Tensor
    scale: torch.Tensor
    coords_mm: torch.Tensor
    sdf: torch.Tensor
    obj: torch.Tensor
    index: torch.Tensor

    def to(self, device) -> ZoomBatch:
        return ZoomBatch(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))


def collate_zoom(items: list[dict]) -> ZoomBatch:
    def stack(key: str) -> torch.Tensor:
        return torch.stack([torch.as_tensor(i[key]) for i in items])

    return ZoomBatch(stack("image"), stack("uv"), stack("depth"), stack("scale"),
                     stack("coords_mm"), stack("sdf"), stack("obj"), stack("index"))  # fmt: skip


class ZoomInstances(torch.utils.data.Dataset):
    """Visible instances of ``obj_ids`` in ``split`` as zoomed training examples (see the module
    docstring); item (epoch, i) is a function of (seed, epoch, i)."""

    def __init__(
        self,
        root: str | Path,
        split: str,
        obj_ids: tuple[int, ...],
        size: int = 64,
        fill: float = 0.8,
        samples: ZoomSampleConfig = ZoomSampleConfig(),
        jitter: Jitter = Jitter(),
        augment_images: bool = True,
        seed: int = 0,
        progress=lambda done, total: None,
    ) -> None:
        self.dataset = BopDataset(root)
        self.objects = [ZoomObject.of(i, self.dataset.load_model(i)) for i in obj_ids]
        self.obj_index = {o.obj_id: k for k, o in enumerate(self.objects)}
        self.size, self.fill, self.samples, self.jitter = size, fill, samples, jitter
        self.augment_images, self.seed, self.epoch = augment_images, seed, 0
        self.examples: list[Example] = [
            example
            for scene_id in self.dataset.scene_ids(split)
            for obj_id in obj_ids
            for example in _visible_examples(self.dataset.scene(split, scene_id), obj_id)
        ]
        if not self.examples:
            why = f"no visible instance of obj_ids {list(obj_ids)} in split {split!r}"
            raise DataError(self.dataset.split_path(split), None, why)
        self._images: dict[Path, np.ndarray] = {}
        self.cache: list[CachedSamples] = []
        for i, example in enumerate(self.examples):
            obj = self.objects[self.obj_index[example.gt.obj_id]]
            rng = np.random.default_rng([seed, 1 << 21, i])
            self.cache.append(cache_samples(obj, example.gt, samples, rng))
            progress(i + 1, len(self.examples))

    def __len__(self) -> int:
        return len(self.examples)

    def source_rgb(self, index: int) -> np.ndarray:
        path = self.examples[index].rgb
        if path is None:
            example = self.examples[index]
            raise DataError(example.scene_path / "rgb", None, f"image {example.im_id} not found")
        if path not in self._images:
            self._images[path] = images.read_rgb(path)
        return self._images[path]

    def gt_zoom(self, index: int, rng: np.random.Generator | None = None) -> Zoom:
        """The zoom of example ``index``: on the GT centre, or perturbed by ``rng``."""
        example = self.examples[index]
        obj = self.objects[self.obj_index[example.gt.obj_id]]
        centre = example.gt.cam_R_obj @ obj.centre + example.gt.cam_t_obj
        roll = 0.0
        if rng is not None:
            j = self.jitter
            direction = centre / np.linalg.norm(centre)
            side = np.cross(direction, [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            up = np.cross(direction, side)
            offset = rng.uniform(-j.shift, j.shift, 2) * obj.radius
            centre = (centre + offset[0] * side + offset[1] * up) * (
                1.0 + rng.uniform(-j.scale, j.scale)
            )
            roll = np.deg2rad(rng.uniform(-j.roll_deg, j.roll_deg))
        return zoom_on_point(example.K, centre, obj.radius, self.size, self.fill, roll)

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        epoch, index = key if isinstance(key, tuple) else (self.epoch, key)
        example = self.examples[index]
        rng = np.random.default_rng([self.seed, epoch, index])
        zoom = self.gt_zoom(index, rng if self.augment_images else None)
        rgb = cv2.warpPerspective(self.source_rgb(index), zoom.homography(example.K),
                                  (self.size, self.size), flags=cv2.INTER_LINEAR)  # fmt: skip
        if self.augment_images:
            rgb = augment(rgb, rng)
        cached = self.cache[index]
        pts = zoom.to_zoom(cached.pts_cam.astype(np.float64))
        uv = pts[:, :2] / pts[:, 2:] * zoom.K[0, 0] + zoom.size / 2.0
        seen = np.flatnonzero((uv >= 0).all(1) & (uv < self.size).all(1) & (pts[:, 2] > 0))
        if len(seen) == 0:
            seen = np.arange(len(pts))
        pick = rng.choice(seen, self.samples.per_view, replace=len(seen) < self.samples.per_view)
        image = rgb.astype(np.float32).transpose(2, 0, 1) / 127.5 - 1.0
        return {
            "image": np.ascontiguousarray(image),
            "uv": uv[pick].astype(np.float32),
            "depth": zoom.depth_offset(pts[pick, 2]).astype(np.float32),
            "scale": np.float32(np.log(zoom.distance / zoom.radius)),
            "coords_mm": cached.coords_obj[pick],
            "sdf": cached.sdf[pick],
            "obj": self.obj_index[example.gt.obj_id],
            "index": index,
        }
