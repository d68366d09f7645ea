"""``ncf demo``: the whole method on the built-in objects."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ncf.app import arguments as arg
from ncf.app.progress import Progress

commands = typer.Typer()
"""The demo command; :mod:`ncf.app.cli` adds them to ``ncf``."""


@commands.command("demo")
@arg.reports_bad_input
def demo_command(
    out: Annotated[Path, typer.Option(help="Output folder (data, results, report.html).")] = Path(
        "outputs/demo"),
    train: Annotated[bool, typer.Option(help="Retrain every model from scratch first.")] = False,
    runs: Annotated[Path | None, typer.Option(
        help="Use the runs in this folder instead of the shipped ones.")] = None,
    workers: Annotated[int, typer.Option(min=1, help="Rendering processes.")] = 2,
    test_seed: Annotated[int | None, typer.Option(
        help="Draw the test split with this seed (default: the recipe's, 12).")] = None,
) -> None:  # fmt: skip
    """The whole method on the built-in objects: synthesise an occluded test split, estimate
    with NCF and both baselines, evaluate (BOP), analyse occlusion, write report.html."""
    from ncf.app.demo import run_demo

    run_demo(out, train=train, runs_dir=runs, workers=workers, say=typer.echo,
             progress_factory=Progress.factory, test_seed=test_seed)  # fmt: skip
