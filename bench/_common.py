"""Helpers shared by the benchmarks."""

from __future__ import annotations

import time

import numpy as np
import torch


def matmul_rate(dtype: torch.dtype, device: str, n: int = 2048, repeats: int = 10) -> float:
    """GFLOP/s of an n × n matmul, median of ``repeats``: the machine's ceiling in the same run."""
    a = torch.randn(n, n, device=device, dtype=dtype)
    b = torch.randn(n, n, device=device, dtype=dtype)
    a @ b
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        a @ b
        if device == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return 2 * n**3 / np.median(times) / 1e9


def planted_run(folder, preset_name: str, obj_id: int = 1, method: str = "ncf"):
    """A run folder with untrained weights of ``preset_name`` for the built-in object
    ``obj_id`` (its real model, coordinate normalisation and a 300–1500 mm range): what a
    benchmark of inference cost needs. Returns the :class:`ncf.runs.Run`."""
    from pathlib import Path

    from safetensors.torch import save_file

    from ncf.bop.ply import write_ply
    from ncf.config import preset
    from ncf.geometry.mesh import coordinate_normalization
    from ncf.methods.registry import method_of
    from ncf.runs import WEIGHTS, Run, RunObject, vertices_digest
    from ncf.synth.objects import builtin_objects

    folder = Path(folder)
    cfg = preset(preset_name)
    obj = builtin_objects()[obj_id]
    source = folder / "source.ply"
    write_ply(source, obj.mesh)
    centre, half = coordinate_normalization(obj.mesh.vertices)
    objects = {obj_id: RunObject(obj_id, tuple(centre), tuple(half), (300.0, 1500.0),
                                 vertices_digest(obj.mesh), 1.0)}  # fmt: skip
    run = Run.create(folder / "run", method, cfg, {"preset": preset_name}, objects,
                     {obj_id: obj.info}, {obj_id: source})  # fmt: skip
    torch.manual_seed(0)
    model = method_of(method, cfg).network(cfg, 1)
    save_file({k: v.contiguous() for k, v in model.state_dict().items()}, str(run.path / WEIGHTS))
    return run
