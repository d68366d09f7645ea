"""Kabsch-RANSAC: a rigid pose from 3D-3D correspondences contaminated by outliers (paper §4.3).

All hypotheses are sampled up front and fitted and scored in batched tensor operations: there is
no Python loop over hypotheses. Scoring all hypotheses against all correspondences is a matrix
product (H × 17) · (17 × N), using ‖R·y + t − x‖² = ‖y‖² + ‖x‖² + ‖t‖² + 2 (Rᵀt)·y − 2 t·x −
2 ⟨R, x yᵀ⟩ on coordinates centred at the centroids (which keeps the float32 cancellation error
≪ τ²), computed over blocks of correspondences that stay in the CPU cache.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ncf.config import INLIER_THRESHOLD_MM
from ncf.geometry.kabsch import kabsch

Array = np.ndarray | torch.Tensor

# Correspondences scored per block: small enough for the CPU cache, large for GPU occupancy.
_CPU_POINT_BLOCK = 2048
_GPU_POINT_BLOCK = 1 << 16
# Hypotheses scored per block when the early stop is on (it is checked after every block).
_EARLY_STOP_BLOCK = 25
# Candidate triplets drawn per requested hypothesis, so degenerate ones can be dropped.
_OVERSAMPLING = 2


@dataclass(frozen=True)
class RansacResult:
    """Outcome of :func:`kabsch_ransac`, in the array type (numpy or torch) of the inputs.

    Attributes:
        R: (3, 3) cam_R_obj; NaN when there is no pose.
        t: (3,) cam_t_obj in mm; NaN when there is no pose.
        inliers: (N,) bool, correspondences within the threshold under (R, t).
        num_inliers: number of True entries in ``inliers``.
        has_pose: False when no pose could be fitted (fewer than 3 correspondences or only
            degenerate triplets).
        num_hypotheses: hypotheses scored (fewer than requested after an early stop).
    """

    R: Array
    t: Array
    inliers: Array
    num_inliers: int
    has_pose: bool
    num_hypotheses: int


def required_iterations(inlier_ratio: float, confidence: float, sample_size: int = 3) -> float:
    """RANSAC iterations for success probability p: log(1 − p) / log(1 − w^n) (paper, fn. 1).

    Args:
        inlier_ratio: w, the fraction of inliers in [0, 1].
        confidence: p in [0, 1).
        sample_size: n, the minimal set size (3 for Kabsch).

    Returns:
        The number of iterations (a float; +inf when w = 0, 0 when w = 1).
    """
    all_inliers = inlier_ratio**sample_size
    if all_inliers <= 0.0:
        return math.inf
    if all_inliers >= 1.0:
        return 0.0
    return math.log(1.0 - confidence) / math.log(1.0 - all_inliers)


def kabsch_ransac(
    pts_obj: Array,
    pts_cam: Array,
    iterations: int = 200,
    threshold: float = INLIER_THRESHOLD_MM,
    seed: int | None = None,
    confidence: float | None = None,
    min_sine: float = 1e-3,
    refine: bool = True,
) -> RansacResult:
    """Fits cam_R_obj, cam_t_obj to correspondences x_i ≈ R·y_i + t by Kabsch-RANSAC.

    Each hypothesis is the Kabsch fit of 3 distinct correspondences; triplets whose points are
    (nearly) collinear in either frame are rejected (sine of the triangle's angle at the first
    point ≤ ``min_sine``). A correspondence is an inlier when ‖R·y + t − x‖ < ``threshold``. The
    hypothesis with most inliers (the first on ties) is refitted by Kabsch on its inliers when
    ``refine`` is set, and the returned inliers are those of the returned pose.

    Args:
        pts_obj: (N, 3) object coordinates y in mm, numpy array or torch tensor (CPU or CUDA).
        pts_cam: (N, 3) camera-frame points x in mm, same type and device.
        iterations: number of hypotheses (the paper uses 200).
        threshold: inlier distance τ in mm (the paper uses 20).
        seed: seeds the triplet sampling; the same seed gives the same result on any device.
        confidence: when set (e.g. 0.99), stop early once the hypotheses scored reach
            :func:`required_iterations` for the best inlier ratio so far. Off by default.
        min_sine: degeneracy tolerance for triplets.
        refine: refit the best hypothesis on all its inliers.

    Returns:
        A :class:`RansacResult`; ``has_pose`` is False (no exception) with fewer than 3
        correspondences or when every sampled triplet is degenerate.
    """
    as_numpy = not isinstance(pts_obj, torch.Tensor)
    y = torch.as_tensor(np.asarray(pts_obj) if as_numpy else pts_obj)
    x = torch.as_tensor(np.asarray(pts_cam) if as_numpy else pts_cam)
    if not y.is_floating_point():
        y = y.double()
    x = x.to(dtype=y.dtype, device=y.device)
    if y.ndim != 2 or y.shape[-1] != 3 or x.shape != y.shape:
        raise ValueError(f"need two (N, 3) arrays, got {tuple(y.shape)} and {tuple(x.shape)}")
    if iterations < 1:
        raise ValueError(f"iterations must be >= 1, got {iterations}")
    n = y.shape[0]
    if n < 3:
        return _no_pose(n, y, as_numpy)

    triplets = _sample_triplets(n, iterations, seed).to(y.device)
    triplets = triplets[_non_degenerate(y[triplets], x[triplets], min_sine)][:iterations]
    if triplets.shape[0] == 0:
        return _no_pose(n, y, as_numpy)

    R_hyp, t_hyp = kabsch(y[triplets].double(), x[triplets].double())
    counts = _count_inliers(y, x, R_hyp, t_hyp, threshold, n, confidence)
    num_scored = counts.shape[0]
    best = int(torch.argmax(counts))  # argmax returns the first maximum: ties keep sample order
    R, t = R_hyp[best], t_hyp[best]
    inliers = _inlier_mask(y, x, R, t, threshold)
    if refine and int(inliers.sum()) >= 3:
        R, t = kabsch(y[inliers].double(), x[inliers].double())
        inliers = _inlier_mask(y, x, R, t, threshold)
    return _result(R, t, inliers, True, num_scored, y, as_numpy)


def _sample_triplets(n: int, count: int, seed: int | None) -> torch.Tensor:
    """(count·oversampling, 3) int64 triplets of distinct indices in [0, n), drawn on the CPU."""
    gen = torch.Generator(device="cpu")
    if seed is None:
        gen.seed()
    else:
        gen.manual_seed(seed)
    size = (count * _OVERSAMPLING,)
    a = torch.randint(0, n, size, generator=gen)
    b = torch.randint(0, n - 1, size, generator=gen)
    c = torch.randint(0, n - 2, size, generator=gen)
    b = b + (b >= a)  # skip a: uniform over the other n − 1 indices
    lo, hi = torch.minimum(a, b), torch.maximum(a, b)
    c = c + (c >= lo)
    c = c + (c >= hi)
    return torch.stack([a, b, c], dim=-1)


def _non_degenerate(tri_obj: torch.Tensor, tri_cam: torch.Tensor, min_sine: float) -> torch.Tensor:
    """(K,) bool: triplets (K, 3, 3) that span a triangle in both frames."""

    def spans(tri: torch.Tensor) -> torch.Tensor:
        e1 = tri[:, 1] - tri[:, 0]
        e2 = tri[:, 2] - tri[:, 0]
        area2 = torch.linalg.vector_norm(torch.linalg.cross(e1, e2), dim=-1)
        lengths = torch.linalg.vector_norm(e1, dim=-1) * torch.linalg.vector_norm(e2, dim=-1)
        return (lengths > 0) & (area2 > min_sine * lengths)

    return spans(tri_obj) & spans(tri_cam)


def _count_inliers(
    y: torch.Tensor,
    x: torch.Tensor,
    R: torch.Tensor,
    t: torch.Tensor,
    threshold: float,
    n: int,
    confidence: float | None,
) -> torch.Tensor:
    """(H',) inlier counts of the hypotheses (H, 3, 3), (H, 3); H' < H after an early stop."""
    c_y, c_x = y.mean(0), x.mean(0)
    yc, xc = y - c_y, x - c_x
    # Hypotheses in centred coordinates: x − c_x = R (y − c_y) + t', t' = R c_y + t − c_x.
    Rf = R.to(y.dtype)
    tc = (Rf @ c_y + t.to(y.dtype)) - c_x
    ones = torch.ones_like(tc[:, :1])
    hyp = torch.cat(
        [
            Rf.reshape(-1, 9),
            (Rf.swapaxes(-1, -2) @ tc[..., None])[..., 0],
            tc,
            ones,
            (tc * tc).sum(-1, keepdim=True),
        ],
        dim=-1,
    )  # (H, 17)
    outer = (xc[:, :, None] * yc[:, None, :]).reshape(n, 9)  # vec(x yᵀ), row-major like R
    const = ((xc * xc).sum(-1) + (yc * yc).sum(-1) - threshold**2)[:, None]
    pts = torch.cat([-2.0 * outer, 2.0 * yc, -2.0 * xc, const, torch.ones_like(const)], dim=-1)
    pts = pts.T.contiguous()  # (17, N): d² − τ² = hyp · pts, an inlier where it is < 0

    # Blocks of points keep each (hypotheses × points) product in cache on the CPU.
    point_block = _CPU_POINT_BLOCK if y.device.type == "cpu" else _GPU_POINT_BLOCK
    hyp_block = _EARLY_STOP_BLOCK if confidence is not None else R.shape[0]
    counts, best = [], 0
    for start in range(0, R.shape[0], hyp_block):
        hyp_part = hyp[start : start + hyp_block]
        count = torch.zeros(hyp_part.shape[0], dtype=torch.int64, device=y.device)
        for p in range(0, n, point_block):
            count += ((hyp_part @ pts[:, p : p + point_block]) < 0).sum(-1)
        counts.append(count)
        if confidence is not None:
            best = max(best, int(count.max()))
            if start + count.shape[0] >= required_iterations(best / n, confidence):
                break
    return torch.cat(counts)


def _inlier_mask(
    y: torch.Tensor, x: torch.Tensor, R: torch.Tensor, t: torch.Tensor, threshold: float
) -> torch.Tensor:
    residual = y.double() @ R.double().T + t.double() - x.double()
    return (residual * residual).sum(-1) < threshold**2


def _no_pose(n: int, like: torch.Tensor, as_numpy: bool) -> RansacResult:
    nan = torch.full((3, 3), math.nan, dtype=torch.float64, device=like.device)
    inliers = torch.zeros(n, dtype=torch.bool, device=like.device)
    return _result(nan, nan[0], inliers, False, 0, like, as_numpy)


def _result(
    R: torch.Tensor,
    t: torch.Tensor,
    inliers: torch.Tensor,
    has_pose: bool,
    num_hypotheses: int,
    like: torch.Tensor,
    as_numpy: bool,
) -> RansacResult:
    num_inliers = int(inliers.sum())
    if as_numpy:
        return RansacResult(
            R=R.double().cpu().numpy(),
            t=t.double().cpu().numpy(),
            inliers=inliers.cpu().numpy(),
            num_inliers=num_inliers,
            has_pose=has_pose,
            num_hypotheses=num_hypotheses,
        )
    return RansacResult(
        R=R.to(like.dtype),
        t=t.to(like.dtype),
        inliers=inliers,
        num_inliers=num_inliers,
        has_pose=has_pose,
        num_hypotheses=num_hypotheses,
    )
