"""The NCF training loss (paper eq. 3–5, docs/design.md): L = L_y + λ·L_s, summed over stacks
(+ λ_n·L_n with a near-surface head: the binary cross-entropy of its logit against |s| < δ, or
|s| < its own δ, ``LossConfig.near_delta``).

L_y = min over symmetry transforms S of (1/N) Σ 1(|ψ(x_i)| < δ) · Huber(y_i, ȳ_i^S), on normalised
object coordinates (the Huber of R̄·y + t̄ against x, up to the rotation-invariant scale);
L_s = (1/N) Σ |clamp(ψ_i, ±δ) − clamp(s_i, ±δ)| in units of sdf_scale (the official code's /50),
computed without the clamp's dead zone: where the prediction lies beyond ±δ on the wrong side of
the clamped target, the paper's term is constant (no gradient), so a network that once predicts
"far outside" everywhere stays there (README, "Deviations from the paper"). We use the distance
to the clamped target there instead; wherever the paper's term has a gradient the two are
equal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import torch
import torch.nn.functional as F

from ncf.config import LossConfig
from ncf.models.field import FieldOutput


@dataclass
class LossTerms:
    """Scalars: total = coords + λ·sdf (+ λ_n·near with a near-surface head; each a mean over
    the batch)."""

    total: torch.Tensor
    coords: torch.Tensor
    sdf: torch.Tensor


SYMMETRY_CHUNK_ELEMENTS = 1 << 18
"""Targets materialised at once in the symmetry search, (b, s, N) points: a chunk of symmetries
small enough to stay in cache (all 315 of a continuous axis at once took 2–3× the time on a CPU;
16 symmetries per chunk for a batch of 16 × 1024 query points)."""


@dataclass
class SymmetryGroup:
    """Examples that share one symmetry set: GT coordinates and the affine map of each symmetry,
    the target under symmetry s being ``coords @ A[s] + b[s]`` (row vectors; a normalisation of
    the coordinates can be folded into A and b). Targets are made for a chunk of symmetries at a
    time, never for all S at once.

    Attributes:
        index: (b,) the examples' positions in the batch.
        coords: (b, N, 3) GT coordinates ȳ.
        A, b: (S, 3, 3) and (S, 3).
    """

    index: torch.Tensor
    coords: torch.Tensor
    A: torch.Tensor
    b: torch.Tensor

    @classmethod
    def of_transforms(cls, index: torch.Tensor, coords: torch.Tensor, R_sym: torch.Tensor,
                      t_sym: torch.Tensor) -> SymmetryGroup:  # fmt: skip
        """The group of symmetry transforms (R_S, t_S) (S, 3, 3), (S, 3): ȳ^S = R_Sᵀ(ȳ − t_S),
        as the pose (R̄R_S, R̄t_S + t̄) maps ȳ^S to the same camera point as (R̄, t̄) maps ȳ; as
        rows, A = R_S and b = −t_Sᵀ R_S."""
        return cls(index, coords, R_sym, -(t_sym[:, None] @ R_sym)[:, 0])

    @property
    def num_symmetries(self) -> int:
        return len(self.A)

    def targets(self, start: int = 0, stop: int | None = None) -> torch.Tensor:
        """(b, s, N, 3): the targets under symmetries start..stop (a view of a (b, N, s, 3)
        tensor: one GEMM over all points, several times faster than a batch of 3×3 products)."""
        A, b = self.A[start:stop], self.b[start:stop]
        s = len(A)
        flat = torch.addmm(b.reshape(1, 3 * s), self.coords.reshape(-1, 3),
                           A.permute(1, 0, 2).reshape(3, 3 * s))  # fmt: skip
        return flat.view(*self.coords.shape[:2], s, 3).transpose(1, 2)

    def chosen(self, best: torch.Tensor) -> torch.Tensor:
        """(b, N, 3): each example's target under its symmetry ``best`` (b,)."""
        return torch.baddbmm(self.b[best][:, None], self.coords, self.A[best])

    def chunks(self) -> list[tuple[int, int]]:
        """(start, stop) ranges of symmetries of about SYMMETRY_CHUNK_ELEMENTS points each."""
        per_symmetry = max(1, self.coords.shape[0] * self.coords.shape[1])
        step = max(1, SYMMETRY_CHUNK_ELEMENTS // per_symmetry)
        return [(k, min(k + step, self.num_symmetries))
                for k in range(0, self.num_symmetries, step)]  # fmt: skip

    def weighted_only(self, pred: torch.Tensor, weight: torch.Tensor
                      ) -> tuple[SymmetryGroup, torch.Tensor, torch.Tensor]:  # fmt: skip
        """The group, ``pred`` (b, N, 3) and ``weight`` (b, N) cut to each example's points of
        non-zero weight (b, K, ·), K the largest count, the rest padded with weight 0: the
        symmetry search's costs are the same, at K / N of the work (a baseline's pixels outside
        the mask, NCF's points away from the surface weigh 0)."""
        kept = weight != 0
        k = int(kept.sum(-1).max()) if kept.numel() else 0
        if k == weight.shape[-1]:
            return self, pred, weight
        order = torch.argsort((~kept).to(torch.uint8), dim=-1, stable=True)[:, :k]
        rows = order[..., None].expand(-1, -1, 3)
        group = SymmetryGroup(self.index, self.coords.gather(1, rows), self.A, self.b)
        return group, pred.gather(1, rows), weight.gather(1, order)

    def best(self, cost: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
        """(b,) per example the symmetry of least ``cost(targets (b, s, N, 3)) → (b, s)``,
        searched chunk by chunk (first of equals)."""
        costs = [cost(self.targets(start, stop)) for start, stop in self.chunks()]
        return torch.cat(costs, dim=1).argmin(dim=1)


@dataclass
class SymmetricTargets:
    """GT coordinates under every symmetry for a batch whose examples may have different
    symmetry sets (several objects): groups of examples with one set each, so that an object
    with 315 symmetry transforms (a continuous axis) does not make every other example pay for
    315. ``groups``: :class:`SymmetryGroup` each; ``size``: B."""

    groups: list[SymmetryGroup]
    size: int

    @classmethod
    def of_transforms(cls, coords: torch.Tensor, R_sym: torch.Tensor, t_sym: torch.Tensor,
                      ) -> SymmetricTargets:  # fmt: skip
        """One group of all B examples of coords (B, N, 3) with one symmetry set (S, 3, 3),
        (S, 3) (see :meth:`SymmetryGroup.of_transforms`)."""
        index = torch.arange(len(coords), device=coords.device)
        return cls([SymmetryGroup.of_transforms(index, coords, R_sym, t_sym)], len(coords))


def _weighted_huber(pred: torch.Tensor, w_mean: torch.Tensor, delta: float, sym: torch.Tensor
                    ) -> torch.Tensor:  # fmt: skip
    """(b, s): Σ_i w_mean_i · Huber(pred_i, sym_i) of pred (b, N, 3) against sym (b, s, N, 3)."""
    per_point = F.huber_loss(pred[:, None].expand_as(sym), sym, reduction="none", delta=delta)
    return torch.einsum("bsn,bn->bs", per_point.sum(-1), w_mean)


def symmetric_huber(
    coords: torch.Tensor,
    targets: SymmetricTargets,
    weight: torch.Tensor,
    delta: float,
) -> torch.Tensor:
    """min over symmetries S of (1/N) Σ weight_i · Huber(y_i, ȳ_i^S), averaged over the batch.

    Args:
        coords: (B, N, 3) predicted coordinates; targets: the GT under every symmetry; weight:
            (B, N) which points count (near-surface points, or mask pixels).
    """
    total = coords.new_zeros(())
    for group in targets.groups:
        pred, w = coords[group.index], weight[group.index]
        # The min's value and gradient are those of its argmin: find it without a graph over
        # all S (an object with a continuous axis has 315), then differentiate that one only.
        if group.num_symmetries > 1:
            with torch.no_grad():
                searched, pred_kept, w_kept = group.weighted_only(pred.detach(), w)
                cost = partial(_weighted_huber, pred_kept, w_kept / w.shape[-1], delta)
                best = searched.best(cost)
        else:
            best = torch.zeros(len(group.index), dtype=torch.long, device=coords.device)
        per_point = F.huber_loss(pred, group.chosen(best), reduction="none", delta=delta).sum(-1)
        total = total + (per_point * w).mean(-1).sum()
    return total / targets.size


def clamped_l1(pred: torch.Tensor, target: torch.Tensor, clamp: float) -> torch.Tensor:
    """|clamp(pred) − target| for a target already clamped to ±clamp, with a gradient wherever
    the prediction is wrong: beyond the clamp on the target's side it is 0 (any value past the
    clamp is right), elsewhere the plain |pred − target| (equal to the clamped form whenever
    |pred| ≤ clamp)."""
    over = torch.relu(clamp - pred)  # target at +clamp: pred must reach +clamp
    under = torch.relu(pred + clamp)  # target at −clamp
    inner = (pred - target).abs()
    return torch.where(target >= clamp, over, torch.where(target <= -clamp, under, inner))


def ncf_loss(
    outputs: list[FieldOutput],
    sdf_gt: torch.Tensor,
    coords_sym: SymmetricTargets,
    cfg: LossConfig,
) -> LossTerms:
    """The loss of one batch, summed over the per-stack outputs.

    Args:
        outputs: per stack, predictions for (B, N) query points.
        sdf_gt: (B, N) GT signed distance in mm.
        coords_sym: normalised GT coordinates under each symmetry.
    """
    near = (sdf_gt.abs() < cfg.sdf_clamp).to(sdf_gt.dtype)  # (B, N)
    head_target = near if cfg.near_delta is None else (sdf_gt.abs() < cfg.near_delta).to(near.dtype)
    clamp = cfg.sdf_clamp / cfg.sdf_scale
    target_sdf = (sdf_gt / cfg.sdf_scale).clamp(-clamp, clamp)
    coords_total = sdf_total = near_total = 0.0
    for out in outputs:
        coords_total = coords_total + symmetric_huber(out.coords, coords_sym, near, cfg.huber_delta)
        sdf_total = sdf_total + clamped_l1(out.sdf / cfg.sdf_scale, target_sdf, clamp).mean()
        if out.near is not None and cfg.near_weight > 0:
            near_total = near_total + F.binary_cross_entropy_with_logits(out.near, head_target)
    total = coords_total + cfg.sdf_weight * sdf_total + cfg.near_weight * near_total
    return LossTerms(total=total, coords=coords_total, sdf=sdf_total)
