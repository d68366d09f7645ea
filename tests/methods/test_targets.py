"""Targets: GT coordinates under each object's symmetries, normalised per object, and the
symmetry-aware coordinate error, against the explicit formulas."""

import numpy as np
import pytest
import torch

import ncf.models.losses as losses
from ncf.geometry import symmetry_transforms
from ncf.methods.base import Targets, coordinate_error

CAN = {"symmetries_continuous": [{"axis": [0.0, 0.0, 1.0], "offset": [0.0, 0.0, 0.0]}]}
BOX = {"symmetries_discrete": [np.diag([1.0, -1.0, -1.0, 1.0]).reshape(16).tolist()]}


@pytest.fixture()
def targets() -> Targets:
    """Three objects: no symmetry, a box with a flip (2), a can with a continuous axis (315)."""
    syms = [symmetry_transforms(info) for info in ({}, BOX, CAN)]
    centres = np.array([[0.0, 0.0, 0.0], [5.0, -3.0, 1.0], [0.0, 0.0, 10.0]])
    halves = np.array([[30.0, 20.0, 15.0], [40.0, 25.0, 15.0], [33.0, 33.0, 60.0]])
    return Targets(centres, halves, syms, torch.device("cpu"))


def batch(seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    coords_mm = torch.rand(5, 30, 3, generator=gen) * 60 - 30
    return coords_mm, torch.tensor([2, 0, 1, 2, 0])


def explicit_mm(targets: Targets, coords_mm, k: int) -> torch.Tensor:
    """(B, S, N, 3): R_Sᵀ(ȳ − t_S) as rows, for object k."""
    return (coords_mm[:, None] - targets.t[k][None, :, None]) @ targets.R[k][None]


def test_groups_hold_each_objects_examples_with_its_own_symmetries(targets):
    coords_mm, obj = batch()
    sym = targets(coords_mm, obj)
    assert sym.size == 5
    assert {tuple(g.index.tolist()): g.num_symmetries for g in sym.groups} == {
        (1, 4): 1,
        (2,): 2,
        (0, 3): 315,
    }
    for group in sym.groups:
        k = int(obj[group.index[0]])
        normalised = (explicit_mm(targets, coords_mm[group.index], k) - targets.centre[k]
                      ) / targets.half[k]  # fmt: skip
        torch.testing.assert_close(group.targets(), normalised, atol=1e-5, rtol=1e-5)
        best = torch.arange(len(group.index)) % group.num_symmetries
        torch.testing.assert_close(
            group.chosen(best), normalised[torch.arange(len(best)), best], atol=1e-5, rtol=1e-5
        )


@pytest.mark.parametrize("chunk", [1 << 20, 7 * 30])
def test_coordinate_error_is_the_least_mean_error_over_the_symmetries(targets, monkeypatch,
                                                                       chunk):  # fmt: skip
    monkeypatch.setattr(losses, "SYMMETRY_CHUNK_ELEMENTS", chunk)
    coords_mm, obj = batch()
    gen = torch.Generator().manual_seed(1)
    pred_norm = torch.rand(5, 30, 3, generator=gen) * 2 - 1
    weight = torch.rand(5, 30, generator=gen) < 0.5
    ours = coordinate_error(pred_norm, coords_mm, obj, weight, targets)
    for e in range(5):
        k = int(obj[e])
        sym = explicit_mm(targets, coords_mm[e : e + 1], k)[0]  # (S, N, 3)
        pred_mm = pred_norm[e] * targets.half[k] + targets.centre[k]
        w = weight[e].float()
        per_sym = ((pred_mm[None] - sym).norm(dim=-1) * w).sum(-1) / w.sum()
        assert ours[e] == pytest.approx(per_sym.min().item(), rel=1e-5)
    # A prediction exactly on a symmetric copy of the GT has no error.
    can = torch.nonzero(obj == 2).flatten()
    on_copy = targets(coords_mm, obj).groups[[g.num_symmetries for g in targets(
        coords_mm, obj).groups].index(315)].chosen(torch.tensor([200, 17]))  # fmt: skip
    pred_norm[can] = on_copy
    assert max(coordinate_error(pred_norm, coords_mm, obj, weight, targets)[i] for i in can
               ) == pytest.approx(0.0, abs=1e-3)  # fmt: skip
