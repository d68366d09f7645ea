"""``ncf train`` and ``ncf snapshot``: a run started, resumed, stopped or carried elsewhere.

The command functions of :mod:`ncf.app.cli` parse; these say what happens and print.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from ncf.app import arguments as arg
from ncf.app.options import build
from ncf.app.progress import Progress
from ncf.config import TrainConfig

if TYPE_CHECKING:  # torch is imported by the commands, not by `ncf --help`
    from ncf.training.stopping import StopRequest

REQUIRED = ("dataset", "split", "obj_ids")
"""The training options a new run needs; a resumed run (or a snapshot) has them stored."""


def train_config(options: dict[str, Any], given: set[str], resume: bool,
                 recipe: str | None = None) -> TrainConfig:  # fmt: skip
    """The run's config: from the options (on top of the named ``recipe``'s settings: an option
    given on the command line changes the recipe, a default does not); or, resuming a run
    folder without ``--dataset``, its stored config with the options ``given`` changed (only
    those a resumed run may change)."""
    from ncf.runs import CONFIG
    from ncf.training.recipes import recipe as named_recipe
    from ncf.training.recipes import with_changes
    from ncf.training.resume import stored_train_config

    out = options["out"]
    if resume and options.get("dataset") is None and (Path(out) / CONFIG).is_file():
        if recipe is not None:
            raise arg.fail("--recipe starts a run: a stored run resumes with its own settings")
        return stored_train_config(out, **changed_fields(options, given, out))
    missing = [name for name in REQUIRED if options.get(name) is None]
    if missing:
        flag = "--" + missing[0].replace("_", "-")
        how = "(or --resume a run folder in --out, or --from-snapshot FILE)"
        raise arg.fail(f"{flag} is required for a new run {how}")
    if recipe is None:
        return build(TrainConfig, options)
    chosen = named_recipe(recipe)
    changes = changed_fields(options, given | set(REQUIRED), out, nested=True)
    return chosen.config(**with_changes(chosen.settings, changes), out=out)


def changed_fields(options: dict[str, Any], given: set[str], out: str,
                   nested: bool = False) -> dict[str, Any]:  # fmt: skip
    """{TrainConfig field: value} of the options given on the command line, parsed; with
    ``nested``, a nested config's as {its field: value} of the options given."""
    parsed = build(TrainConfig, {k: v for k, v in options.items() if k in given},
                   dataset="", split="", obj_ids=(), out=out)  # fmt: skip
    fields = {name.split("__")[0] for name in given} - {"out"}
    changes = {name: getattr(parsed, name) for name in fields}
    if nested:
        for name in fields & {key.split("__")[0] for key in given if "__" in key}:
            inner = {key.split("__", 1)[1] for key in given if key.startswith(f"{name}__")}
            changes[name] = {key: getattr(changes[name], key) for key in inner}
    return changes


def restore_snapshot(file: Path, options: dict[str, Any], given: set[str],
                     models: Path | None) -> TrainConfig:  # fmt: skip
    """Restores the snapshot ``file`` into ``--out`` (rendering its data where it is missing,
    checking it against the snapshot's digests) and returns the config that trains on."""
    from ncf.training.resume import stored_train_config
    from ncf.training.snapshot import read_snapshot, restore

    snapshot = read_snapshot(file)
    out = options["out"]
    typer.echo(f"{file}: step {snapshot.state.step} of {snapshot.target_steps}", err=True)
    workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    with Progress("render", "img") as bar:
        restore(snapshot, out, options.get("dataset"), models, workers,
                lambda line: typer.echo(line, err=True),
                lambda split, done, total: bar.update(done, total))  # fmt: skip
    changes = changed_fields(options, given - {"dataset"}, out)
    return stored_train_config(out, **changes)


def run_training(cfg: TrainConfig, resume: bool, stop: StopRequest) -> None:
    """Trains until done or stopped; prints the last step, or how to continue, and exits with
    the stop's code (0, 143 for SIGTERM, 130 for SIGINT)."""
    from ncf.methods.registry import LOSS_TERMS
    from ncf.training.loop import train
    from ncf.training.resume import continue_command

    def first_signal(name: str) -> None:
        typer.echo(f"{name}: stopping after this step (Ctrl-C again aborts)", err=True)

    with stop.catching_signals(first_signal), \
            Progress("train", "step", None if cfg.epochs else cfg.steps) as bar:  # fmt: skip
        terms = LOSS_TERMS[cfg.method]
        logs = train(cfg, resume, lambda log: bar.step(log, terms),
                     Progress.named("cache", "instance"), stop)  # fmt: skip
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if stop.reason is not None:
        if int(os.environ.get("RANK", "0")) == 0:
            typer.echo(f"stopped at step {stop.step} of {cfg.steps} ({stop.reason}), "
                       f"checkpoint in {cfg.out}; continue with: "
                       f"{continue_command(cfg.out, world)}")  # fmt: skip
        raise typer.Exit(stop.exit_code)
    last = logs[-1] if logs else None
    typer.echo(f"step {last.step}: loss {last.loss:.4f} in {last.seconds:.0f} s; run in "
               f"{cfg.out}" if last else f"nothing to do: {cfg.out} is at step {cfg.steps}")


def snapshot(run: Path, file: Path, every_hours: float = 0.0, moments: str = "auto") -> None:
    """``ncf snapshot RUN FILE [--every-hours H] [--moments M]``."""
    import shlex

    from ncf.training.snapshot import due, write_snapshot

    hours = due(run, file, every_hours)
    if hours is not None:
        typer.echo(f"{file}: kept, {hours:.2f} h of training behind the run (written every "
                   f"{every_hours:g} h)")  # fmt: skip
        return
    written = write_snapshot(run, file, moments)
    size = file.stat().st_size / 1e6
    command = shlex.join(["ncf", "train", "--from-snapshot", str(file), "--out", "DIR"])
    typer.echo(f"{file}: step {written.state.step} of {written.target_steps}, {size:.1f} MB; "
               f"continue on any machine with: {command}")  # fmt: skip
