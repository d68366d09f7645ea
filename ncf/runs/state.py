"""The training state: everything a run needs to go on from a step exactly as if it had never
stopped — the model's and the optimizer's tensors, the random generators, the step and the
seconds trained. A run folder keeps it as ``state.safetensors``; a snapshot
(:mod:`ncf.training.snapshot`) carries it to another machine.

The optimizer's per-parameter state is stored as ``opt.INDEX.NAME`` (e.g. ``opt.3.exp_avg``),
the generators as ``rng.torch`` and ``rng.cuda.N`` (uint8 tensors); nothing is unpickled.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from ncf.errors import DataError


@dataclass
class TrainingState:
    """A run's state after ``step`` optimizer steps (tensors on the CPU)."""

    step: int
    seconds: float
    """Seconds of training up to ``step`` (validation and data preparation excluded)."""
    model: dict[str, torch.Tensor]
    optimizer: dict[int, dict[str, torch.Tensor]]
    """The optimizer's ``state_dict()["state"]``: per parameter index, its named tensors."""
    rng: dict[str, torch.Tensor]

    @classmethod
    def capture(cls, model: torch.nn.Module, optimizer: torch.optim.Optimizer, step: int,
                seconds: float) -> TrainingState:  # fmt: skip
        """The state of ``model`` and ``optimizer`` now, copied to the CPU."""
        weights = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
        moments = {
            int(index): {name: torch.as_tensor(value).detach().cpu().contiguous()
                         for name, value in state.items()}
            for index, state in optimizer.state_dict()["state"].items()
        }  # fmt: skip
        rng = {"torch": torch.get_rng_state()}
        if torch.cuda.is_available() and torch.cuda.is_initialized():
            rng |= {f"cuda.{i}": s for i, s in enumerate(torch.cuda.get_rng_state_all())}
        return cls(step, seconds, weights, moments, rng)

    def restore(self, model: torch.nn.Module, optimizer: torch.optim.Optimizer,
                path: Path) -> None:  # fmt: skip
        """Loads the state into ``model`` and ``optimizer`` and the random generators;
        DataError naming ``path`` when it does not fit them."""
        load_weights(model, self.model, path)
        state_dict = optimizer.state_dict()
        state_dict["state"] = {i: dict(s) for i, s in self.optimizer.items()}
        try:
            optimizer.load_state_dict(state_dict)
        except (ValueError, KeyError, RuntimeError) as error:
            raise DataError(path, "opt", f"does not match the optimizer ({error})") from None
        torch.set_rng_state(self.rng["torch"])
        cuda = [self.rng[k] for k in sorted(self.rng) if k.startswith("cuda.")]
        if cuda and torch.cuda.is_available() and len(cuda) == torch.cuda.device_count():
            torch.cuda.set_rng_state_all(cuda)

    def tensors(self) -> dict[str, torch.Tensor]:
        """The flat safetensors form (see the module docstring)."""
        out = {"step": torch.tensor(self.step), "seconds": torch.tensor(self.seconds,
                                                                        dtype=torch.float64)}
        out |= {f"model.{k}": v for k, v in self.model.items()}
        for index, state in self.optimizer.items():
            out |= {f"opt.{index}.{name}": value for name, value in state.items()}
        return out | {f"rng.{k}": v for k, v in self.rng.items()}

    @classmethod
    def from_tensors(cls, tensors: dict[str, torch.Tensor], path: Path) -> TrainingState:
        """The inverse of :meth:`tensors`; DataError naming ``path`` without a step. States
        written before the seconds and the generators were kept read as 0 s and the current
        generator."""
        if "step" not in tensors:
            raise DataError(path, "step", "missing: not a training state of `ncf train`")
        model, optimizer, rng = {}, {}, {}
        for key, value in tensors.items():
            kind, _, rest = key.partition(".")
            if kind == "model":
                model[rest] = value
            elif kind == "opt":
                index, name = rest.split(".", 1)
                optimizer.setdefault(int(index), {})[name] = value
            elif kind == "rng":
                rng[rest] = value
        rng.setdefault("torch", torch.get_rng_state())
        seconds = float(tensors["seconds"]) if "seconds" in tensors else 0.0
        return cls(int(tensors["step"]), seconds, model, optimizer, rng)


def load_weights(model: torch.nn.Module, weights: dict[str, torch.Tensor], path: Path,
                 against: str = "the run's config") -> None:  # fmt: skip
    """``model.load_state_dict(weights)``, a mismatch reported as one line naming ``path`` and
    what the weights were meant to fit (``against``)."""
    try:
        model.load_state_dict(weights)
    except RuntimeError as error:
        first = next((line.strip() for line in str(error).splitlines()[1:] if line.strip()),
                     str(error).splitlines()[0])  # fmt: skip
        first = first if len(first) <= 200 else first[:199] + "…"  # a list of every key
        raise DataError(path, None, f"does not match {against}: {first}") from None
