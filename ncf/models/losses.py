"""The NCF training loss (paper eq. 3–5, docs/design.md): L = L_y + λ·L_s, summed over stacks.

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

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from ncf.config import LossConfig
from ncf.models.field import FieldOutput


@dataclass
class LossTerms:
    """Scalars: total = coords + λ·sdf (each a mean over the batch)."""

    total: torch.Tensor
    coords: torch.Tensor
    sdf: torch.Tensor


def symmetric_targets(
    coords: torch.Tensor, R_sym: torch.Tensor, t_sym: torch.Tensor
) -> torch.Tensor:
    """GT coordinates under every symmetry: ȳ^S = R_Sᵀ(ȳ − t_S), as the pose (R̄R_S, R̄t_S + t̄)
    maps ȳ^S to the same camera point as (R̄, t̄) maps ȳ.

    Args:
        coords: (B, N, 3) GT object coordinates ȳ (any consistent unit).
        R_sym, t_sym: (S, 3, 3) and (S, 3) symmetry transforms in that unit.

    Returns:
        (B, S, N, 3).
    """
    shifted = coords[:, None] - t_sym[None, :, None, :]
    return shifted @ R_sym[None]  # row vectors: (ȳ − t)ᵀ R = (Rᵀ(ȳ − t))ᵀ


@dataclass
class SymmetricTargets:
    """GT coordinates under every symmetry for a batch whose examples may have different
    symmetry sets (several objects): groups of examples with one set each, so that an object
    with 315 symmetry transforms (a continuous axis) does not make every other example pay for
    315. ``groups``: (example indices (b,), targets (b, S, N, 3)); ``size``: B."""

    groups: list[tuple[torch.Tensor, torch.Tensor]]
    size: int

    @classmethod
    def of(cls, targets: SymmetricTargets | torch.Tensor) -> SymmetricTargets:
        """Itself, or one group of all examples for a (B, S, N, 3) tensor."""
        if isinstance(targets, SymmetricTargets):
            return targets
        index = torch.arange(len(targets), device=targets.device)
        return cls([(index, targets)], len(targets))


def symmetric_huber(
    coords: torch.Tensor,
    coords_sym: SymmetricTargets | torch.Tensor,
    weight: torch.Tensor,
    delta: float,
) -> torch.Tensor:
    """min over symmetries S of (1/N) Σ weight_i · Huber(y_i, ȳ_i^S), averaged over the batch.

    Args:
        coords: (B, N, 3) predicted coordinates; coords_sym: targets per symmetry ((B, S, N, 3)
            or :class:`SymmetricTargets`); weight: (B, N) which points count (near-surface
            points, or mask pixels).
    """
    targets = SymmetricTargets.of(coords_sym)
    total = coords.new_zeros(())
    for index, sym in targets.groups:
        pred, w = coords[index], weight[index]
        # The min's value and gradient are those of its argmin: find it without a graph over
        # all S (an object with a continuous axis has 315), then differentiate that one only.
        if sym.shape[1] > 1:
            with torch.no_grad():
                per_point = F.huber_loss(pred[:, None].expand_as(sym), sym, reduction="none",
                                         delta=delta).sum(-1)  # fmt: skip
                best = (per_point * w[:, None]).mean(-1).argmin(dim=1)  # (b,)
            chosen = sym[torch.arange(len(index), device=sym.device), best]
        else:
            chosen = sym[:, 0]
        per_point = F.huber_loss(pred, chosen, reduction="none", delta=delta).sum(-1)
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
    coords_sym: torch.Tensor,
    cfg: LossConfig,
) -> LossTerms:
    """The loss of one batch, summed over the per-stack outputs.

    Args:
        outputs: per stack, predictions for (B, N) query points.
        sdf_gt: (B, N) GT signed distance in mm.
        coords_sym: normalised GT coordinates under each symmetry ((B, S, N, 3) from
            :func:`symmetric_targets`, S = 1 for an object without symmetries, or
            :class:`SymmetricTargets`).
    """
    near = (sdf_gt.abs() < cfg.sdf_clamp).to(sdf_gt.dtype)  # (B, N)
    clamp = cfg.sdf_clamp / cfg.sdf_scale
    target_sdf = (sdf_gt / cfg.sdf_scale).clamp(-clamp, clamp)
    coords_total = sdf_total = 0.0
    for out in outputs:
        coords_total = coords_total + symmetric_huber(out.coords, coords_sym, near, cfg.huber_delta)
        sdf_total = sdf_total + clamped_l1(out.sdf / cfg.sdf_scale, target_sdf, clamp).mean()
    return LossTerms(
        total=coords_total + cfg.sdf_weight * sdf_total, coords=coords_total, sdf=sdf_total
    )
