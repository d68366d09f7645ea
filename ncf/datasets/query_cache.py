"""Zoom mode's query points, computed once per training instance, in parallel, and kept on disk.

Every instance's query points and targets (:func:`ncf.datasets.zoom.cache_samples`: ray casting
and inside tests on the posed model) are a function of its object, its GT pose, the sample
settings and a generator seeded by (seed, index). So they are computed by as many processes as
the run has threads (``torch.get_num_threads()``: ``OMP_NUM_THREADS``), each instance with its
own generator, giving the same numbers as one process; and kept in ncf's cache folder
(:func:`cache_folder`) under a key of exactly those inputs, memory-mapped when read, so that a
run that resumes on the same machine, its validation split and DataLoader workers read them
instead of computing them (the 17,375 instances of the LM-O recipe took 11–14 min on one core).

    CACHE/zoom-queries/KEY/   pts.npy (M, 3), coords.npy (M, 3), sdf.npy (M,) float32 and
                              offsets.npy (n + 1,) int64: instance i's points are
                              offsets[i]:offsets[i + 1]; key.json: what the key hashes
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from ncf.cache import cache_folder
from ncf.config import ZoomSampleConfig

ARRAYS = ("pts", "coords", "sdf")
DRAWN_PER_STEP = frozenset({"per_view", "mask_pixels", "other_pixels"})
"""Sample settings that the cached points do not depend on (a step's draw from them)."""
CHUNK = 64
"""Instances per task of a building process."""


def mesh_digest(mesh) -> str:
    """SHA-256 of a mesh's vertices (float64, mm) and faces: the model the points are on."""
    sha = hashlib.sha256(np.ascontiguousarray(mesh.vertices, np.float64).tobytes())
    sha.update(np.ascontiguousarray(mesh.faces, np.int64).tobytes())
    return sha.hexdigest()


def cache_key(instances: Sequence[tuple[str, np.ndarray, np.ndarray]], samples: ZoomSampleConfig,
              seed: int) -> tuple[str, dict]:  # fmt: skip
    """(key, what it hashes) for instances given as (their object's :func:`mesh_digest`,
    cam_R_obj (3, 3), cam_t_obj (3,)) in example order."""
    sha = hashlib.sha256()
    for digest, R, t in instances:
        sha.update(digest.encode())
        sha.update(np.ascontiguousarray(R, np.float64).tobytes())
        sha.update(np.ascontiguousarray(t, np.float64).tobytes())
    settings = {k: v for k, v in asdict(samples).items() if k not in DRAWN_PER_STEP}
    described = {"instances": len(instances), "poses_sha256": sha.hexdigest(),
                 "samples": settings, "seed": seed, "version": 1}  # fmt: skip
    key = hashlib.sha256(json.dumps(described, sort_keys=True).encode()).hexdigest()[:24]
    return key, described


class QueryCache:
    """The cached points of n instances: :meth:`of` (i) gives instance i's (pts_cam, coords_obj,
    sdf), arrays (P, 3), (P, 3), (P,) float32 — views into the memory-mapped files."""

    def __init__(self, arrays: dict[str, np.ndarray], offsets: np.ndarray) -> None:
        self.arrays, self.offsets = arrays, offsets

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def of(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        part = slice(int(self.offsets[index]), int(self.offsets[index + 1]))
        return tuple(self.arrays[name][part] for name in ARRAYS)

    @classmethod
    def read(cls, folder: Path) -> QueryCache:
        arrays = {name: np.load(folder / f"{name}.npy", mmap_mode="r") for name in ARRAYS}
        return cls(arrays, np.load(folder / "offsets.npy"))


_BUILD: dict = {}
"""What a building process computes instances with (set before the processes fork)."""


def _compute(indices: list[int]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    return [_BUILD["compute"](i) for i in indices]


def load_or_build(key: str, described: dict, count: int,
                  compute: Callable[[int], tuple[np.ndarray, np.ndarray, np.ndarray]],
                  progress: Callable[[int, int], None] = lambda done, total: None,
                  ) -> QueryCache:  # fmt: skip
    """The cache ``key`` of ``count`` instances, read from disk, or built by ``compute(i)`` →
    (pts_cam, coords_obj, sdf) in as many processes as torch has threads, written (atomically)
    and read back. Where the cache folder cannot be written, the built cache stays in memory."""
    folder = cache_folder() / "zoom-queries" / key
    if (folder / "offsets.npy").is_file():
        cache = QueryCache.read(folder)
        if len(cache) == count:
            progress(count, count)
            return cache
    parts = _build(count, compute, progress)
    offsets = np.concatenate([[0], np.cumsum([len(p[2]) for p in parts])]).astype(np.int64)
    arrays = {name: np.concatenate([p[k] for p in parts]) for k, name in enumerate(ARRAYS)}
    try:
        staging = folder.with_name(f"{key}.{os.getpid()}.partial")
        staging.mkdir(parents=True, exist_ok=True)
        for name, array in (*arrays.items(), ("offsets", offsets)):
            np.save(staging / f"{name}.npy", array)
        (staging / "key.json").write_text(json.dumps(described, indent=1, sort_keys=True))
        shutil.rmtree(folder, ignore_errors=True)
        os.replace(staging, folder)
    except OSError:  # a read-only or full disk: train from memory
        shutil.rmtree(staging, ignore_errors=True)
        return QueryCache(arrays, offsets)
    return QueryCache.read(folder)


def _build(count: int, compute, progress) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    chunks = [list(range(i, min(i + CHUNK, count))) for i in range(0, count, CHUNK)]
    processes = min(torch.get_num_threads(), len(chunks))
    parts: list = []
    _BUILD["compute"] = compute
    try:
        if processes <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            for chunk in chunks:
                parts += _compute(chunk)
                progress(len(parts), count)
            return parts
        with multiprocessing.get_context("fork").Pool(processes, _single_threaded) as pool:
            for done in pool.imap(_compute, chunks):
                parts += done
                progress(len(parts), count)
        return parts
    finally:
        _BUILD.clear()


def _single_threaded() -> None:
    torch.set_num_threads(1)
