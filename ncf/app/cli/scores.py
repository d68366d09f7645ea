"""``ncf`` commands that score estimates: the BOP'19 evaluation and the paper's occlusion
analyses."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ncf.app import arguments as arg
from ncf.app.progress import Progress

commands = typer.Typer()
"""The scoring commands; :mod:`ncf.app.cli` adds them to ``ncf``."""


@commands.command("evaluate")
@arg.reports_bad_input
def evaluate_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder (with models_eval/).")],
    out: Annotated[Path, typer.Option(help="Folder for scores, tables and errors.")],
    results: Annotated[Path | None, typer.Option(
        help="BOP19 results CSV (METHOD_DATASET-SPLIT.csv).")] = None,
    detections: Annotated[Path | None, typer.Option(
        help="Instead: a BOP detections JSON (recall at IoU ≥ 0.5, centre error).")] = None,
    split: Annotated[str | None, typer.Option(
        help="Split folder (default: from the results file name, e.g. test).")] = None,
    targets: arg.Targets = None,
    errors: Annotated[str, typer.Option(help="Comma-separated error types.")] = "vsd,mssd,mspd",
    dataset_name: Annotated[str | None, typer.Option(
        help="BOP dataset name for image size and VSD δ (default: from the file name).")] = None,
) -> None:  # fmt: skip
    """BOP'19 scores of a results file, identical to bop_toolkit's eval_bop19_pose.py (or the
    recall of a detections file)."""
    from ncf.eval import evaluate as ev

    if (results is None) == (detections is None):
        raise arg.fail("give --results (poses) or --detections (boxes)")
    if detections is not None:
        typer.echo(ev.evaluate_detections_to_folder(dataset, detections, out, split, targets))
        return
    with Progress("evaluate", "img") as bar:
        evaluation, folder = ev.evaluate_to_folder(dataset, results, out, split, targets, errors,
                                                   dataset_name, bar.update)  # fmt: skip
    for note in evaluation.notes:
        typer.echo(f"note: {note}", err=True)
    typer.echo(ev.format_evaluation(evaluation) + f"\nwrote {folder / 'scores_bop19.json'}")


@commands.command("analyze")
@arg.reports_bad_input
def analyze_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder.")],
    results: Annotated[list[Path], typer.Option(help="Results CSV; repeat for several methods.")],
    out: Annotated[Path, typer.Option(help="Folder for the tables, JSON and analysis.png.")],
    split: Annotated[str, typer.Option(help="Split folder.")] = "test",
    correspondences: Annotated[Path | None, typer.Option(
        help="Folder of SCENE_IM_OBJ.safetensors correspondences.")] = None,
    targets: arg.Targets = None,
) -> None:  # fmt: skip
    """The paper's occlusion analyses: MSSD and correspondence inliers against visibility, and
    per-object AR of several methods (Table 2 layout)."""
    from ncf.app.commands import analyze

    table, notes = analyze(dataset, results, out, split, correspondences, targets)
    for note in notes:
        typer.echo(f"note {note}", err=True)
    typer.echo("per-object AR:\n" + table)
    typer.echo(f"wrote {out / 'analysis.png'}")
