"""``ncf train``: the training loop, top to bottom (paper §4.4: RMSProp, lr 1e-4, batch 4).

A run folder holds ``weights.safetensors`` (the model), ``config.json`` (the resolved model and
training configs), ``state.safetensors`` (optimizer state and step; no pickles) and ``log.csv``.
The data order and every sample are functions of (seed, epoch, index), so ``resume`` continues
exactly where a run stopped. Started by ``torchrun --nproc-per-node N`` the same loop trains with
DDP (gloo on CPU, nccl on CUDA), each process taking every N-th example.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from safetensors.torch import load_file, save_file

from ncf.bop.files import atomic_path, write_text
from ncf.config import ModelConfig, SampleConfig, preset
from ncf.datasets.instances import ObjectInstances
from ncf.errors import DataError
from ncf.geometry.mesh import coordinate_normalization
from ncf.geometry.symmetry import symmetry_transforms
from ncf.methods.registry import METHODS, Method
from ncf.models.losses import LossTerms, symmetric_targets


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    dataset: str
    split: str
    obj_id: int
    out: str
    preset: str = "small"
    method: str = "ncf"
    depth_input: str = "standardized"
    """standardized (see FieldConfig.depth_unit_mm; learns several times faster) or raw (the
    paper's z/f)."""
    """ncf, or the paper's 2D-3D baselines bl-full / bl-visib (full or visible GT mask)."""
    steps: int = 1000
    epochs: float | None = None
    """When set, the number of steps is epochs × instances / (batch size × processes)."""
    batch_size: int = 4
    lr: float = 1e-4
    optimizer: str = "rmsprop"
    """rmsprop (the paper's) or adam (learns faster on short CPU budgets)."""
    seed: int = 0
    device: str = "auto"
    """auto (CUDA when present), cpu or cuda."""
    precision: str = "fp32"
    """fp32 or bf16 (autocast)."""
    checkpoint_every: int = 200
    log_every: int = 10
    workers: int = 0
    """DataLoader worker processes preparing batches (0: in the training process)."""
    val_split: str | None = None
    """A held-out split of the same dataset for validation (None: no validation)."""
    val_every: int = 200
    val_examples: int = 16
    val_poses: int = 4
    """Held-out images whose pose is estimated at each validation (NCF only; 0: none)."""
    augment: bool = True
    roll_deg: float = 0.0
    """Camera-roll augmentation: each training image turned about the optical axis by a uniform
    angle in ±roll_deg, its GT pose with it (exact; not in the paper, whose augmentation is
    photometric only). 0: none."""
    samples: SampleConfig = dataclasses.field(default_factory=SampleConfig)
    """Query points per training image (the paper's counts by default)."""


@dataclass
class StepLog:
    step: int
    loss: float
    coords: float
    sdf: float
    seconds: float


OPTIMIZERS = {"rmsprop": torch.optim.RMSprop, "adam": torch.optim.Adam}


def make_optimizer(model: torch.nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    if cfg.optimizer not in OPTIMIZERS:
        raise DataError(
            "optimizer", None, f"unknown {cfg.optimizer!r}; choose from {', '.join(OPTIMIZERS)}"
        )
    return OPTIMIZERS[cfg.optimizer](model.parameters(), lr=cfg.lr)


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise DataError("--device cuda", None, "CUDA is not available on this machine")
    return torch.device(name)


class _Targets:
    """Normalised GT coordinates under every symmetry of the object, for a batch."""

    def __init__(self, dataset: ObjectInstances, device: torch.device) -> None:
        info = dataset.dataset.models_info("models")[dataset.obj_id]
        R_s, t_s = symmetry_transforms(info)
        self.R = torch.as_tensor(R_s, dtype=torch.float32, device=device)
        self.t = torch.as_tensor(t_s, dtype=torch.float32, device=device)
        centre, half = coordinate_normalization(dataset.mesh.vertices)
        self.centre = torch.as_tensor(centre, dtype=torch.float32, device=device)
        self.half = torch.as_tensor(half, dtype=torch.float32, device=device)

    def __call__(self, coords_mm: torch.Tensor) -> torch.Tensor:
        return (symmetric_targets(coords_mm, self.R, self.t) - self.centre) / self.half


DEPTH_UNIT_OF_RADIUS = 0.5


def standardized_depth(model_cfg: ModelConfig, dataset: ObjectInstances) -> ModelConfig:
    """``model_cfg`` with the depth input centred on the median GT depth of the training
    instances and in units of half the object's radius (FieldConfig.depth_unit_mm).

    Measured on renders of the built-in pebble (radius 41.5 mm), tiny preset, 8 images
    overfitted for 200 Adam steps: coordinate error 16.4 mm with the raw z/f (it stalls: the MLP
    barely uses the depth, so the front and the back surface get the mean of their coordinates),
    10.5 mm with the unit half the radius (9.8 mm with a quarter)."""
    depths = [example.gt.cam_t_obj[2] for example in dataset.examples]
    field = dataclasses.replace(
        model_cfg.field,
        depth_centre_mm=float(np.median(depths)),
        depth_unit_mm=DEPTH_UNIT_OF_RADIUS * dataset.radius,
    )
    return dataclasses.replace(model_cfg, field=field)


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
        persistent_workers=False,
    )  # fmt: skip
    yield from enumerate(loader, start=start_step)


def train(
    cfg: TrainConfig,
    resume: bool = False,
    progress: Callable[[StepLog], None] = lambda log: None,
) -> list[StepLog]:
    """Trains (or resumes) the run ``cfg.out``; returns the logged steps of this call."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    device = _device(cfg.device)
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    model_cfg = preset(cfg.preset)
    out = Path(cfg.out)
    if cfg.method not in METHODS:
        raise DataError("method", None, f"unknown {cfg.method!r}; choose from {', '.join(METHODS)}")
    method = METHODS[cfg.method]
    dataset = method.dataset(cfg.dataset, cfg.split, cfg.obj_id, model_cfg, cfg.samples,
                             cfg.augment, cfg.seed, cfg.roll_deg)  # fmt: skip
    if cfg.epochs is not None:
        steps = math.ceil(cfg.epochs * len(dataset) / (cfg.batch_size * world))
        cfg = dataclasses.replace(cfg, steps=max(steps, 1), epochs=None)
    if cfg.depth_input == "standardized":
        model_cfg = standardized_depth(model_cfg, dataset)
        dataset.model_cfg = model_cfg
    elif cfg.depth_input != "raw":
        raise DataError("depth_input", None, f"standardized or raw, got {cfg.depth_input!r}")
    torch.manual_seed(cfg.seed)
    model = method.model(model_cfg).to(device)
    optimizer = make_optimizer(model, cfg)
    start = 0
    if resume and (out / "state.safetensors").is_file():
        start = load_checkpoint(out, model, optimizer)
    net = torch.nn.parallel.DistributedDataParallel(model) if world > 1 else model
    targets = _Targets(dataset, device)
    if rank == 0:
        save_run_config(out, model_cfg, cfg, targets)
    validation = None
    if cfg.val_split is not None:
        validation = method.dataset(cfg.dataset, cfg.val_split, cfg.obj_id, model_cfg,
                                    cfg.samples, False, cfg.seed + 1)  # fmt: skip
    logs: list[StepLog] = []
    began = time.perf_counter()
    for step, batch in _batches(dataset, method, cfg, start, rank, world):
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
            _append_log(out / "log.csv", log)
        if rank == 0 and (log.step % cfg.checkpoint_every == 0 or log.step == cfg.steps):
            save_checkpoint(out, model, optimizer, log.step)
        if (
            validation is not None
            and rank == 0
            and (log.step % cfg.val_every == 0 or log.step == cfg.steps)
        ):
            errors = validate(model, method, validation, targets, model_cfg, cfg, device)
            _append_csv(out / "val.csv", {"step": log.step, **errors})
    if world > 1:
        dist.barrier()
    return logs


def _append_log(path: Path, log: StepLog) -> None:
    _append_csv(path, dataclasses.asdict(log))


def _append_csv(path: Path, row: dict) -> None:
    new = not path.is_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as f:
        if new:
            f.write(",".join(row) + "\n")
        f.write(
            ",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row.values()) + "\n"
        )


@torch.no_grad()
def validate(
    model: torch.nn.Module,
    method: Method,
    dataset: ObjectInstances,
    targets: _Targets,
    model_cfg: ModelConfig,
    cfg: TrainConfig,
    device: torch.device,
) -> dict[str, float]:
    """Mean errors (:meth:`Method.errors`) on the first ``val_examples`` held-out examples."""
    model.eval()
    errors: dict[str, list[float]] = {}
    count = min(cfg.val_examples, len(dataset))
    for start in range(0, count, cfg.batch_size):
        keys = range(start, min(start + cfg.batch_size, count))
        batch = method.collate([dataset[(0, i)] for i in keys]).to(device)
        for name, values in method.errors(model, batch, targets, model_cfg).items():
            errors.setdefault(name, []).extend(values)
    means = {name: float(np.mean(values)) for name, values in errors.items()}
    if method.mask is None and cfg.val_poses > 0:
        means["pose_recall_mssd"] = pose_recall(model, dataset, targets, cfg.val_poses, device)
    model.train()
    return means


def pose_recall(model, dataset: ObjectInstances, targets: _Targets, count: int, device) -> float:
    """Share of the first ``count`` held-out instances whose pose, estimated by the whole method
    (coarse-to-fine, fp32; query depths within 3 radii of the GT depth, to keep validation
    short), has MSSD < 0.1 × diameter (symmetry-aware). Leaves the model in eval mode."""
    from ncf.eval.metrics import mssd
    from ncf.inference.estimate import InferenceConfig, PoseEstimator

    estimator = PoseEstimator(model, dataset.obj_id, targets.centre.cpu().numpy(),
                              targets.half.cpu().numpy(), device, InferenceConfig(levels=1),
                              channels_last=False)  # fmt: skip
    syms = (targets.R.cpu().numpy().astype(np.float64), targets.t.cpu().numpy().astype(np.float64))
    vertices = dataset.mesh.vertices
    hits = []
    for index, example in enumerate(dataset.examples[:count]):
        gt, radius = example.gt, dataset.radius
        z = float(gt.cam_t_obj[2])
        near_far = (max(z - 3 * radius, 1.0), z + 3 * radius)  # around the GT depth: validation
        result = estimator.estimate(dataset.source_rgb(index), example.K, near_far)
        error = mssd(result.cam_R_obj, result.cam_t_obj, gt.cam_R_obj, gt.cam_t_obj, vertices,
                     syms) if result.has_pose else np.inf  # fmt: skip
        hits.append(error < 0.1 * 2 * radius)
    return float(np.mean(hits)) if hits else float("nan")


def save_run_config(out: Path, model_cfg: ModelConfig, cfg: TrainConfig, targets: _Targets) -> None:
    """config.json: the model and training configs and what inference needs of the object
    (its id and the coordinate normalisation, mm), so a run is usable without its dataset."""
    content = {
        "model": dataclasses.asdict(model_cfg),
        "train": dataclasses.asdict(cfg),
        "object": {
            "obj_id": cfg.obj_id,
            "coord_centre": targets.centre.tolist(),
            "coord_half": targets.half.tolist(),
        },
    }
    write_text(out / "config.json", json.dumps(content, indent=1, sort_keys=True))


def save_checkpoint(out: Path, model: torch.nn.Module, optimizer, step: int) -> None:
    """state.safetensors (the step, the model and the optimizer tensors: all that resuming
    needs, in one atomic file, so a kill between two writes cannot mix steps), then
    weights.safetensors (the model alone, for inference), each atomically."""
    weights = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    tensors = {"step": torch.tensor(step), **{f"model.{k}": v for k, v in weights.items()}}
    for index, state in optimizer.state_dict()["state"].items():
        for name, value in state.items():
            tensors[f"opt.{index}.{name}"] = torch.as_tensor(value).detach().cpu().contiguous()
    with atomic_path(out / "state.safetensors") as tmp:
        save_file(tensors, str(tmp))
    with atomic_path(out / "weights.safetensors") as tmp:
        save_file(weights, str(tmp), metadata={"step": str(step)})


def load_checkpoint(out: Path, model: torch.nn.Module, optimizer) -> int:
    """Loads model and optimizer state from state.safetensors (safetensors only: nothing is
    unpickled); returns the step."""
    path = out / "state.safetensors"
    try:
        tensors = load_file(str(path))
    except Exception as error:  # safetensors raises its own types for foreign files
        raise DataError(path, None, f"not a safetensors training state ({error})") from None
    if "step" not in tensors:
        raise DataError(path, "step", "missing: not a training state of `ncf train`")
    weights = {k[len("model.") :]: v for k, v in tensors.items() if k.startswith("model.")}
    try:
        model.load_state_dict(weights)
    except RuntimeError as error:
        first = str(error).splitlines()[0]
        raise DataError(path, "model", f"does not match the run's config: {first}") from None
    state_dict = optimizer.state_dict()
    state: dict[int, dict] = {}
    for key, value in tensors.items():
        if key.startswith("opt."):
            _, index, name = key.split(".", 2)
            state.setdefault(int(index), {})[name] = value
    state_dict["state"] = state
    optimizer.load_state_dict(state_dict)
    return int(tensors["step"])
