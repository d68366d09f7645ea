"""``ncf train``: the training loop, top to bottom, the same for every method.

The data order and every sample are functions of (seed, epoch, index), so ``resume`` continues
exactly where a run stopped — on another machine too, and to more ``steps`` than first asked.
Started by ``torchrun --nproc-per-node N`` the same loop trains with DDP (gloo on CPU, nccl on
CUDA), each process taking every N-th example of a step.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from ncf.config import TrainConfig, preset
from ncf.datasets.examples import InstanceSet
from ncf.errors import DataError
from ncf.geometry.mesh import bounding_sphere, coordinate_normalization
from ncf.methods.base import Method, Targets, resolve_precision
from ncf.methods.registry import method_of, resolve_device
from ncf.methods.zoom import sphere_box_ratio
from ncf.models.losses import LossTerms
from ncf.models.pyramid import require_imagenet, start_from_imagenet
from ncf.runs import (
    CONFIG,
    STATE,
    WEIGHTS,
    Run,
    RunObject,
    check_resume,
    checkpoint_step,
    kept_test_defaults,
    load_weights,
    read_csv,
    vertices_digest,
)
from ncf.runs.state import TrainingState
from ncf.training.stopping import StopRequest, ignore_stop_signals
from ncf.training.validation import validate


@dataclass
class StepLog:
    """One step: the losses (mean over processes) and the seconds of training so far (this
    run's earlier calls included, validation excluded)."""

    step: int
    loss: float
    coords: float
    sdf: float
    seconds: float


OPTIMIZERS = {"rmsprop": torch.optim.RMSprop, "adam": torch.optim.Adam, "adamw": torch.optim.AdamW}
FUSED_OPTIMIZERS = ("adam", "adamw")
VALIDATION_SEED = 1
"""The validation examples' sampling seed: one for every run, whatever its training seed, so
that the curves of two seeds of one recipe are measured on the same points (it was seed + 1,
the same for the runs of seed 0)."""


def make_optimizer(model: torch.nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    if cfg.optimizer not in OPTIMIZERS:
        why = f"unknown {cfg.optimizer!r}; choose from {', '.join(OPTIMIZERS)}"
        raise DataError("optimizer", None, why)
    # Adam's fused kernel: one pass over each parameter instead of the multi-tensor
    # implementation's several (bench/train.py --legacy)
    fused = {"fused": True} if cfg.optimizer in FUSED_OPTIMIZERS else {}
    return OPTIMIZERS[cfg.optimizer](model.parameters(), lr=cfg.lr, **fused)


def learning_rate(cfg: TrainConfig, step: int) -> float:
    """The learning rate of step ``step`` (0-based): linear warm-up over ``warmup_steps``, then
    constant or a cosine decay that reaches 0 at ``steps``."""
    warm = min(1.0, (step + 1) / cfg.warmup_steps) if cfg.warmup_steps > 0 else 1.0
    if cfg.schedule == "cosine":
        progress = min(max(step - cfg.warmup_steps, 0) / max(cfg.steps - cfg.warmup_steps, 1), 1)
        return cfg.lr * warm * 0.5 * (1.0 + math.cos(math.pi * progress))
    return cfg.lr * warm


def _order(n: int, seed: int, epoch: int) -> np.ndarray:
    return np.random.default_rng([seed, 1 << 20, epoch]).permutation(n)


class _StepSampler(torch.utils.data.Sampler):
    """The (epoch, index) keys of each step's batch from ``start_step`` on; step s uses a fixed
    slice of its epoch's permutation, so any step is produced without replaying earlier ones."""

    def __init__(self, n: int, cfg: TrainConfig, start_step: int, rank: int, world: int) -> None:
        self.n, self.cfg, self.start, self.rank, self.world = n, cfg, start_step, rank, world

    def __len__(self) -> int:
        return max(self.cfg.steps - self.start, 0)

    def __iter__(self):
        per_step = self.cfg.batch_size * self.world
        steps_per_epoch = max(self.n // per_step, 1)
        for step in range(self.start, self.cfg.steps):
            epoch, position = divmod(step, steps_per_epoch)
            order = np.resize(_order(self.n, self.cfg.seed, epoch), max(self.n, per_step))
            chunk = order[position * per_step : (position + 1) * per_step][self.rank :: self.world]
            yield [(epoch, int(i)) for i in chunk]


def _batches(dataset, method: Method, cfg: TrainConfig, start_step: int, rank: int, world: int):
    """Yields (step, batch) from ``start_step`` on (see :class:`_StepSampler`)."""
    sampler = _StepSampler(len(dataset), cfg, start_step, rank, world)
    loader = torch.utils.data.DataLoader(
        dataset, batch_sampler=sampler, collate_fn=method.collate, num_workers=cfg.workers,
        persistent_workers=False, worker_init_fn=ignore_stop_signals if cfg.workers else None,
    )  # fmt: skip
    yield from enumerate(loader, start=start_step)


def run_objects(dataset: InstanceSet) -> dict[int, RunObject]:
    """What the run records of each training object for inference (see :class:`RunObject`)."""
    out = {}
    for obj in dataset.objects:
        centre, half = coordinate_normalization(obj.mesh.vertices)
        sphere_centre, radius = bounding_sphere(obj.mesh.vertices)
        ratios = [
            sphere_box_ratio(e.bbox_obj, e.K, e.gt.cam_R_obj @ sphere_centre + e.gt.cam_t_obj,
                             radius)
            for e in dataset.examples
            if e.gt.obj_id == obj.obj_id and e.bbox_obj is not None and e.bbox_obj[2] > 0
        ]  # fmt: skip
        out[obj.obj_id] = RunObject(
            obj_id=obj.obj_id,
            coord_centre=tuple(float(v) for v in centre),
            coord_half=tuple(float(v) for v in half),
            depth_range=dataset.depth_range(obj.obj_id),
            digest=vertices_digest(obj.mesh),
            box_ratio=float(np.median(ratios)) if ratios else 1.0,
        )
    return out


def _seconds_before(run: Run, state: TrainingState) -> float:
    """Training seconds up to the checkpoint ``state`` (so that a resumed run's seconds
    continue): the state's own count, or for a state written before it kept one, the last
    logged row's."""
    if state.seconds > 0:
        return state.seconds
    rows = [r for r in read_csv(run.path / "log.csv") if r["step"] <= state.step]
    return rows[-1]["seconds"] if rows else 0.0


class _StoppedWhilePreparing(Exception):
    """Raised by the preparation's progress callback when a stop is asked before training."""


def initial_weights(cfg: TrainConfig, resume: bool) -> dict[str, torch.Tensor] | None:
    """The weights of run ``cfg.init_from`` that start a new run (None without one, or when
    the run resumes from its own checkpoint, which needs the source no more: a run folder
    copied to another machine resumes without it). Checked before any data is prepared: the
    source must be a run of the same method, preset and near-surface head or none (its tensors'
    shapes are checked when they are loaded)."""
    if cfg.init_from is None or (resume and (checkpoint_step(cfg.out) or 0) > 0):
        return None
    source = Path(cfg.init_from)
    if source.resolve() == Path(cfg.out).resolve():
        raise DataError("--init-from", None, f"{source} is this run's own folder (use --resume)")
    run = Run.read(source)
    if run.method != cfg.method:
        why = f"a {run.method} run, and this run trains {cfg.method}"
        raise DataError(source / CONFIG, "method", why)
    if run.train.get("preset") != cfg.preset:
        why = f"the {run.train.get('preset')!r} network, and this run's is {cfg.preset!r}"
        raise DataError(source / CONFIG, "train.preset", why)
    if (run.model.loss.near_weight > 0) != (cfg.loss.near_weight > 0):
        has = "has" if run.model.loss.near_weight > 0 else "has no"
        why = f"the source {has} a near-surface head, and this run's λ_n is {cfg.loss.near_weight}"
        raise DataError(source / CONFIG, "model.loss.near_weight", why)
    return run.weights()


def check_objects(cfg: TrainConfig, multi_object: bool) -> None:
    if not multi_object and len(cfg.obj_ids) != 1:
        why = f"a full-image preset trains one object, got {len(cfg.obj_ids)} (use a zoom preset)"
        raise DataError("--obj-ids", None, why)
    if len(set(cfg.obj_ids)) != len(cfg.obj_ids) or not cfg.obj_ids:
        raise DataError("--obj-ids", None, f"need distinct obj_ids, got {list(cfg.obj_ids)}")


def train(
    cfg: TrainConfig,
    resume: bool = False,
    progress: Callable[[StepLog], None] = lambda log: None,
    preparing: Callable[[str, int, int], None] = lambda what, done, total: None,
    stop: StopRequest | None = None,
) -> list[StepLog]:
    """Trains (or resumes) the run ``cfg.out``; returns the logged steps of this call.
    ``preparing(what, done, total)`` follows the preparation of the data (e.g. the query
    points cached per instance in zoom mode). With ``stop``, the run ends early after the step
    at which it asks to (a time limit, a signal: :class:`StopRequest`), writes a checkpoint
    there and records the step and the reason in ``stop``; asked during the preparation of the
    data, it returns before training, its last checkpoint kept."""
    stop = stop or StopRequest()
    try:
        return _train(cfg, resume, progress, preparing, stop)
    except _StoppedWhilePreparing as stopped:
        stop.stopped(str(stopped), checkpoint_step(cfg.out) or 0)
        return []


def _train(cfg: TrainConfig, resume: bool, progress: Callable[[StepLog], None],
           preparing: Callable[[str, int, int], None],
           stop: StopRequest) -> list[StepLog]:  # fmt: skip
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    stored_step = checkpoint_step(cfg.out) or 0

    def prepare(what: str, done: int, total: int) -> None:
        preparing(what, done, total)
        # Under DDP only the agreed check after a step stops: a process leaving its preparation
        # alone would leave the others waiting for it.
        reason = stop.requested(stored_step) if world == 1 else None
        if reason is not None:
            raise _StoppedWhilePreparing(reason)

    device = resolve_device(cfg.device)
    cfg = dataclasses.replace(cfg, precision=resolve_precision(cfg.precision, device))
    if resume:
        check_resume(cfg.out, dataclasses.asdict(cfg))
        if cfg.epochs is None and (checkpoint_step(cfg.out) or 0) >= cfg.steps:
            return []  # finished: return before preparing data (a zoom cache takes minutes)
    initial = initial_weights(cfg, resume)
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    model_cfg = preset(cfg.preset)
    if cfg.loss.near_delta is not None and cfg.loss.near_weight <= 0:
        raise DataError("--near-delta", None, "a head's own δ needs a head (--near-weight > 0)")
    if cfg.loss.near_weight > 0 and cfg.method != "ncf":
        why = f"a near-surface head is NCF's, not {cfg.method}'s"
        raise DataError("--near-weight", None, why)
    model_cfg = dataclasses.replace(model_cfg, loss=cfg.loss)
    method = method_of(cfg.method, model_cfg)
    check_objects(cfg, method.multi_object)
    if initial is None and not (resume and (Path(cfg.out) / STATE).is_file()):
        require_imagenet(model_cfg)  # before the data preparation, which can take long
    augmentation = cfg.augmentation if cfg.augment else False
    dataset = method.dataset(cfg, cfg.split, model_cfg, augmentation, cfg.seed,
                             lambda done, total: prepare(cfg.split, done, total))  # fmt: skip
    if cfg.epochs is not None:
        steps = math.ceil(cfg.epochs * len(dataset) / (cfg.batch_size * world))
        cfg = dataclasses.replace(cfg, steps=max(steps, 1), epochs=None)
    model_cfg = method.prepare(model_cfg, dataset, cfg)
    if resume:
        model_cfg = kept_test_defaults(model_cfg, cfg.out)
    torch.manual_seed(cfg.seed)
    model = method.network(model_cfg, len(dataset.objects)).to(device)
    optimizer = make_optimizer(model, cfg)
    infos = {o.obj_id: o.info for o in dataset.objects}
    files = {o.obj_id: o.model_path for o in dataset.objects}
    run = Run(Path(cfg.out), cfg.method, model_cfg, dataclasses.asdict(cfg), run_objects(dataset))
    start, seconds_before = 0, 0.0
    if resume and run.has_checkpoint():
        state = run.load_state()
        state.restore(model, optimizer, run.path / STATE)
        start, seconds_before = state.step, _seconds_before(run, state)
    elif initial is not None:
        load_weights(model, initial, Path(cfg.init_from) / WEIGHTS,
                     against=f"this run's network (--preset {cfg.preset})")  # fmt: skip
    else:
        start_from_imagenet(model)  # where the network has ImageNet features, e.g. a detector
    net = torch.nn.parallel.DistributedDataParallel(model) if world > 1 else model
    targets = Targets.of(dataset, device)
    if rank == 0:
        run = Run.create(run.path, run.method, run.model, run.train, run.objects, infos, files)
        for name in ("log.csv", "val.csv"):
            run.drop_rows_after(name, start)
    validation = None
    if cfg.val_split is not None:
        validation = method.dataset(
            cfg, cfg.val_split, model_cfg, False, VALIDATION_SEED,
            lambda done, total: prepare(cfg.val_split, done, total),
        )  # fmt: skip
    logs: list[StepLog] = []
    began = time.perf_counter() - seconds_before
    for step, batch in _batches(dataset, method, cfg, start, rank, world):
        for group in optimizer.param_groups:
            group["lr"] = learning_rate(cfg, step)
        optimizer.zero_grad(set_to_none=True)
        terms = method.loss(net, batch.to(device), targets, model_cfg, cfg.precision)
        terms.total.backward()
        optimizer.step()
        terms = LossTerms(terms.total.detach(), terms.coords.detach(), terms.sdf.detach())
        if world > 1:  # report the mean over processes
            values = torch.stack([terms.total, terms.coords, terms.sdf]).detach()
            dist.all_reduce(values)
            terms = LossTerms(*(values / world))
        log = StepLog(step + 1, float(terms.total), float(terms.coords), float(terms.sdf),
                      time.perf_counter() - began)  # fmt: skip
        logs.append(log)
        progress(log)
        if rank == 0 and (log.step % cfg.log_every == 0 or log.step == cfg.steps):
            run.append_csv("log.csv", dataclasses.asdict(log))
        saved = log.step % cfg.checkpoint_every == 0 or log.step == cfg.steps
        if rank == 0 and saved:
            run.save_checkpoint(TrainingState.capture(model, optimizer, log.step, log.seconds))
        if (
            validation is not None
            and rank == 0
            and (log.step % cfg.val_every == 0 or log.step == cfg.steps)
        ):
            mark = time.perf_counter()
            errors = validate(model, method, validation, run, targets, model_cfg, cfg, device)
            began += time.perf_counter() - mark  # seconds count training only
            row = {"step": log.step, "views": log.step * cfg.batch_size * world,
                   "seconds": round(log.seconds, 1), **errors}  # fmt: skip
            run.append_csv("val.csv", row)
        reason = stop.agreed(log.step, world, device) if log.step < cfg.steps else None
        if reason is not None:
            if rank == 0 and not saved:
                state = TrainingState.capture(model, optimizer, log.step, log.seconds)
                run.save_checkpoint(state)
            stop.stopped(reason, log.step)
            break
    if world > 1:
        dist.barrier()
    return logs
