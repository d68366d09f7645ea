"""Object symmetries discretised exactly as bop_toolkit's misc.get_symmetry_transformations.

See docs/evaluation.md §3. A transform S = (R_S, t_S) acts in the model frame; the pose that is
equivalent to the GT (R_g, t_g) under S is (R_g·R_S, R_g·t_S + t_g).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ncf.geometry.transforms import axis_angle_to_matrix


def symmetry_transforms(
    model_info: Any, max_sym_disc_step: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """The model's symmetry transforms, identity first.

    Discrete set D = {I} ∪ symmetries_discrete. Each continuous symmetry (axis a, offset o) gives
    n = ceil(π / max_sym_disc_step) rotations R_i = Rot(a, i·2π/n), i = 0..n−1, with
    t_i = o − R_i·o. With continuous symmetries the result is every pair (continuous after
    discrete): R = R_c·R_d, t = R_c·t_d + t_c; the lists of several continuous symmetries are
    concatenated, not composed. Counts: 1 (none), 315 (one continuous axis), |D|·315.

    Args:
        model_info: a :class:`ncf.bop.ModelInfo` or one ``models_info.json`` entry (a
            mapping with optional ``symmetries_discrete`` / ``symmetries_continuous``).
        max_sym_disc_step: the largest allowed vertex displacement between two consecutive
            continuous steps, as a fraction of the diameter (BOP: 0.01).

    Returns:
        R (S, 3, 3) and t (S, 3) float64, t in mm.
    """
    discrete, continuous = _symmetry_lists(model_info)
    R_disc = [np.eye(3)] + [np.asarray(m, np.float64).reshape(4, 4)[:3, :3] for m in discrete]
    t_disc = [np.zeros(3)] + [np.asarray(m, np.float64).reshape(4, 4)[:3, 3] for m in discrete]
    R_cont: list[np.ndarray] = []
    t_cont: list[np.ndarray] = []
    steps = math.ceil(math.pi / max_sym_disc_step)
    for sym in continuous:
        offset = np.asarray(sym["offset"], np.float64)
        for i in range(steps):
            R = axis_angle_to_matrix(np.asarray(sym["axis"], np.float64), i * 2.0 * math.pi / steps)
            R_cont.append(R)
            t_cont.append(offset - R @ offset)
    if not R_cont:
        return np.stack(R_disc), np.stack(t_disc)
    Rc, tc = np.stack(R_cont), np.stack(t_cont)  # (C, 3, 3), (C, 3)
    Rd, td = np.stack(R_disc), np.stack(t_disc)  # (D, 3, 3), (D, 3)
    R = Rc[None] @ Rd[:, None]  # (D, C, 3, 3): discrete-major order, as the toolkit loops
    t = (Rc[None] @ td[:, None, :, None])[..., 0] + tc[None]
    return R.reshape(-1, 3, 3), t.reshape(-1, 3)


def _symmetry_lists(model_info: Any) -> tuple[list, list]:
    if isinstance(model_info, Mapping):
        return (
            list(model_info.get("symmetries_discrete", [])),
            list(model_info.get("symmetries_continuous", [])),
        )
    discrete = [np.asarray(m).reshape(16) for m in model_info.symmetries_discrete]
    continuous = [{"axis": s.axis, "offset": s.offset} for s in model_info.symmetries_continuous]
    return discrete, continuous
