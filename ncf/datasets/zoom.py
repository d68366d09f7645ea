"""Training examples of object-centric (zoom mode) NCF and baselines, several objects at once.

Each example is one visible GT instance. Its image is warped into a zoom onto the object
(:mod:`ncf.geometry.zoom`) whose centre and distance are the GT ones perturbed as a detector errs
(dynamic zoom-in: a lateral shift and a relative distance error), turned about the zoom axis by a
random roll. NCF's query points and their targets (object coordinates, ray SDF) are computed
once per instance in the real camera frame and cached: a zoom only turns the camera about its
centre, so the cached points map into any zoom by a rotation and their ray SDFs stay exact. A
step then costs an image warp and a point rotation per example instead of ray casting.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from ncf.bop import GroundTruth
from ncf.config import ZoomConfig, ZoomSampleConfig
from ncf.datasets.augment import augment
from ncf.datasets.examples import InstanceSet, TrainingObject
from ncf.datasets.full_image import stack_items
from ncf.datasets.pixels import MaskKind, PixelBatch, read_instance_mask, sample_pixels
from ncf.datasets.queries import PosedModel, surface_points
from ncf.datasets.query_cache import cache_key, load_or_build, mesh_digest
from ncf.geometry.camera import unproject
from ncf.geometry.mesh import bounding_sphere
from ncf.geometry.zoom import Zoom, zoom_on_point
from ncf.models.hourglass import image_tensor
from ncf.render.raycast import ObjectRaycaster


@dataclass(frozen=True)
class ZoomJitter:
    """How far a training zoom's centre and distance are from the GT (uniform)."""

    shift: float = 0.15
    """Lateral centre error, up to this many object radii in each image direction."""
    scale: float = 0.10
    """Relative distance error, up to ± this share."""
    roll_deg: float = 180.0
    """Turn about the zoom axis, up to ± this many degrees."""


@dataclass
class CachedSamples:
    """One instance's query points in the real camera frame: pts_cam (P, 3) mm,
    coords_obj (P, 3) mm, sdf (P,) mm (ray SDF, negative inside)."""

    pts_cam: np.ndarray
    coords_obj: np.ndarray
    sdf: np.ndarray


def cache_samples(obj: TrainingObject, gt: GroundTruth, cfg: ZoomSampleConfig,
                  rng: np.random.Generator) -> CachedSamples:  # fmt: skip
    """Query points around one posed instance — near the surface, in the bounding sphere, in a
    larger ball, on the camera rays through the surface — balanced between inside and outside,
    with their targets (as the paper's training samples, in an object-sized region)."""
    posed = PosedModel(obj.mesh, gt.cam_R_obj, gt.cam_t_obj)
    centre_obj, radius = bounding_sphere(obj.mesh.vertices)
    centre = gt.cam_R_obj @ centre_obj + gt.cam_t_obj
    near = surface_points(posed.vertices, obj.mesh.faces, cfg.near_surface, rng)
    near += rng.normal(0.0, cfg.surface_sigma, near.shape)

    def ball(n: int, r: float) -> np.ndarray:
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return centre + d * r * rng.random((n, 1)) ** (1 / 3)

    candidates = np.concatenate([
        near, ball(cfg.in_sphere, radius), ball(cfg.in_ball, cfg.ball_radius * radius),
        along_rays(posed, cfg.along_rays, cfg.ball_radius * radius, rng),
    ])  # fmt: skip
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
    sdf = np.where(np.isfinite(sdf), sdf, 1e4)  # a ray that misses the model: far outside
    return CachedSamples(pts.astype(np.float32), coords.astype(np.float32), sdf.astype(np.float32))


def along_rays(posed: PosedModel, n: int, reach: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) points on the camera rays through n surface points of the posed model, each moved
    along its ray by a uniform offset within ± ``reach`` mm (kept in front of the camera)."""
    if n == 0:
        return np.zeros((0, 3))
    hits = surface_points(posed.vertices, posed.mesh.faces, n, rng)
    distance = np.linalg.norm(hits, axis=1, keepdims=True)
    moved = distance + rng.uniform(-reach, reach, (n, 1))
    return hits / distance * np.maximum(moved, 1e-3 * distance)


def zoom_inputs(zoom: Zoom, pts_zoom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The field's inputs for zoom-frame points (N, 3) mm: zoom pixels uv (N, 2) and depth
    offsets (N,) in object radii."""
    z = pts_zoom[:, 2:3]
    uv = pts_zoom[:, :2] / np.where(np.abs(z) > 1e-9, z, 1e-9) * zoom.K[0, 0] + zoom.size / 2.0
    return uv, zoom.depth_offset(pts_zoom[:, 2])


def zoom_scale(zoom: Zoom) -> float:
    """log(distance / radius): the zoom's scale, an input of the zoomed field."""
    return float(np.log(zoom.distance / zoom.radius))


@dataclass
class ZoomFieldBatch:
    """image (B, 3, S, S) in [-1, 1]; uv (B, N, 2) zoom pixels; depth (B, N) zoom-frame depth
    offsets in object radii; scale (B,) log(distance / radius); coords_mm (B, N, 3) GT object
    coordinates; sdf (B, N) mm; obj (B,) object index; index (B,) example index."""

    image: torch.Tensor
    uv: torch.Tensor
    depth: torch.Tensor
    scale: torch.Tensor
    coords_mm: torch.Tensor
    sdf: torch.Tensor
    obj: torch.Tensor
    index: torch.Tensor

    def to(self, device) -> ZoomFieldBatch:
        return ZoomFieldBatch(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))


def collate_zoom_fields(items: list[dict]) -> ZoomFieldBatch:
    return stack_items(items, ZoomFieldBatch)


class ZoomViews(InstanceSet):
    """Instances of ``obj_ids`` seen through jittered zooms (see the module docstring)."""

    def __init__(self, root: str | Path, split: str, obj_ids: tuple[int, ...],
                 zoom: ZoomConfig, samples: ZoomSampleConfig | None = None,
                 jitter: ZoomJitter | None = None, augment_images: bool | str = True,
                 seed: int = 0) -> None:  # fmt: skip
        super().__init__(root, split, obj_ids, augment_images, seed)
        self.zoom_cfg = zoom
        self.samples, self.jitter = samples or ZoomSampleConfig(), jitter or ZoomJitter()
        self._spheres = [bounding_sphere(o.mesh.vertices) for o in self.objects]
        self._images: dict[Path, np.ndarray] = {}

    def source_rgb(self, index: int) -> np.ndarray:
        """The stored image, decoded once and kept (a zoom reads a few thousand pixels of it;
        decoding the JPEG would cost more than the rest of the example)."""
        path = self.examples[index].rgb
        if path not in self._images:
            self._images[path] = super().source_rgb(index)
        return self._images[path]

    def zoom(self, index: int, rng: np.random.Generator | None = None) -> Zoom:
        """The zoom of example ``index``: on the GT centre, or perturbed by ``rng``."""
        example = self.examples[index]
        k = self.obj_index[example.gt.obj_id]
        centre_obj, radius = self._spheres[k]
        centre = example.gt.cam_R_obj @ centre_obj + example.gt.cam_t_obj
        roll = 0.0
        if rng is not None:
            j = self.jitter
            direction = centre / np.linalg.norm(centre)
            side = np.cross(direction, [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            up = np.cross(direction, side)
            offset = rng.uniform(-j.shift, j.shift, 2) * radius
            scale = 1.0 + rng.uniform(-j.scale, j.scale)
            centre = (centre + offset[0] * side + offset[1] * up) * scale
            roll = np.deg2rad(rng.uniform(-j.roll_deg, j.roll_deg))
        cfg = self.zoom_cfg
        return zoom_on_point(example.K, centre, radius, cfg.size, cfg.fill, roll)

    def zoomed(self, key: int | tuple[int, int]):
        """(index, rng, zoom, zoomed rgb (S, S, 3) uint8) of item ``key``."""
        epoch, index = self.key(key)
        rng = self.rng(epoch, index)
        zoom = self.zoom(index, rng if self.augment_images else None)
        size = self.zoom_cfg.size
        rgb = cv2.warpPerspective(self.source_rgb(index), zoom.homography(self.examples[index].K),
                                  (size, size), flags=cv2.INTER_LINEAR)  # fmt: skip
        if self.augment_images:
            rgb = augment(rgb, rng, self.augmentation)
        return index, rng, zoom, rgb


class ZoomFieldExamples(ZoomViews):
    """Zoom-mode NCF examples (keys of :class:`ZoomFieldBatch`); the instances' query points
    computed at build, or read from the cache on disk (:mod:`ncf.datasets.query_cache`)."""

    def __init__(self, *args, progress=lambda done, total: None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        digests = [mesh_digest(o.mesh) for o in self.objects]
        instances = [(digests[self.obj_index[e.gt.obj_id]], e.gt.cam_R_obj, e.gt.cam_t_obj)
                     for e in self.examples]  # fmt: skip
        key, described = cache_key(instances, self.samples, self.seed)
        self.cache = load_or_build(key, described, len(self.examples), self._samples, progress)

    def _samples(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Instance ``index``'s query points (:func:`cache_samples`), as arrays."""
        rng = np.random.default_rng([self.seed, 1 << 21, index])
        cached = cache_samples(self.object_of(index), self.examples[index].gt, self.samples, rng)
        return cached.pts_cam, cached.coords_obj, cached.sdf

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        index, rng, zoom, rgb = self.zoomed(key)
        pts_cam, coords_obj, sdf = self.cache.of(index)
        pts = zoom.to_zoom(pts_cam.astype(np.float64))
        uv, depth = zoom_inputs(zoom, pts)
        size = self.zoom_cfg.size
        seen = np.flatnonzero((uv >= 0).all(1) & (uv < size).all(1) & (pts[:, 2] > 0))
        if len(seen) == 0:
            seen = np.arange(len(pts))
        n = self.samples.per_view
        pick = rng.choice(seen, n, replace=len(seen) < n)
        return {
            "image": image_tensor(rgb),
            "uv": uv[pick].astype(np.float32),
            "depth": depth[pick].astype(np.float32),
            "scale": np.float32(zoom_scale(zoom)),
            "coords_mm": coords_obj[pick],
            "sdf": sdf[pick],
            "obj": self.obj_index[self.examples[index].gt.obj_id],
            "index": index,
        }


class ZoomPixelExamples(ZoomViews):
    """Zoom-mode baseline examples (keys of :class:`ncf.datasets.pixels.PixelBatch`): zoom
    pixels, the mask warped into the zoom, coordinates by ray casting the object alone through
    the zoom's pixel centres."""

    def __init__(self, *args, mask: MaskKind = "full", **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.mask = mask
        self._casters: dict[int, ObjectRaycaster] = {}

    def caster(self, index: int) -> ObjectRaycaster:
        """The ray caster of example ``index``'s object (built at its first use)."""
        obj_id = self.examples[index].gt.obj_id
        if obj_id not in self._casters:
            self._casters[obj_id] = ObjectRaycaster(self.object_of(index).mesh)
        return self._casters[obj_id]

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        index, rng, zoom, rgb = self.zoomed(key)
        example = self.examples[index]
        size = self.zoom_cfg.size
        mask = read_instance_mask(example, self.mask).astype(np.uint8)
        mask_zoom = cv2.warpPerspective(mask, zoom.homography(example.K), (size, size),
                                        flags=cv2.INTER_NEAREST) > 0  # fmt: skip
        R, t = zoom.pose_to_zoom(example.gt.cam_R_obj, example.gt.cam_t_obj)
        hits = self.caster(index).cast(R, t, zoom.K, size, size)
        mask_zoom &= hits.depth > 0
        uv, inside = sample_pixels(mask_zoom, self.samples.mask_pixels,
                                   self.samples.other_pixels, rng)  # fmt: skip
        cols, rows = uv[:, 0].astype(int), uv[:, 1].astype(int)
        depth = hits.depth[rows, cols].astype(np.float64)
        pts = unproject(uv, np.where(depth > 0, depth, 1.0), zoom.K)
        coords = (pts - t) @ R
        coords[~inside] = 0.0
        return {
            "image": image_tensor(rgb),
            "uv": uv.astype(np.float32),
            "coords_mm": coords.astype(np.float32),
            "mask": inside.astype(np.float32),
            "obj": self.obj_index[example.gt.obj_id],
            "index": index,
        }


__all__ = ["PixelBatch", "ZoomFieldBatch", "ZoomFieldExamples", "ZoomJitter",
           "ZoomPixelExamples", "collate_zoom_fields"]  # fmt: skip
