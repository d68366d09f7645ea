"""``ncf`` commands of one's own data: BOP datasets checked, toy datasets, synthetic renders,
the built-in objects, photographs for backgrounds, a split's preview."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ncf.app import arguments as arg
from ncf.app.options import build, config_options, with_options
from ncf.app.progress import Progress
from ncf.synth.config import SynthConfig
from ncf.synth.job import SynthJob

commands = typer.Typer()
"""The data commands; :mod:`ncf.app.cli` adds them to ``ncf``."""


@commands.command("check-dataset")
@arg.reports_bad_input
def check_dataset_command(
    path: arg.Folder,
    split: Annotated[str | None, typer.Option(help="Check only this split.")] = None,
    max_problems: Annotated[int, typer.Option(help="Print at most this many problems.")] = 50,
) -> None:
    """Validate a BOP dataset and print a summary; exit code 2 if anything is wrong."""
    from ncf.bop.check import check_dataset, format_problems, format_report

    report = check_dataset(path, split=split, progress=Progress.factory("check", unit="scene"))
    typer.echo(format_report(report))
    if not report.ok:
        typer.echo(format_problems(report, max_problems), err=True)
        raise typer.Exit(code=2)


@commands.command("toy-dataset")
@arg.reports_bad_input
def toy_dataset_command(
    out: Annotated[Path, typer.Argument(help="Folder to write the dataset to.", metavar="OUT")],
    images: Annotated[int, typer.Option(min=1, help="Number of test views.")] = 3,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
) -> None:
    """Write a tiny complete BOP dataset (two procedural objects, a few views)."""
    from ncf.synth.toy import write_toy_dataset

    if out.exists() and any(out.iterdir()):
        raise arg.fail(f"{out}: folder exists and is not empty")
    write_toy_dataset(out, num_images=images, seed=seed)
    typer.echo(f"wrote a toy BOP dataset with {images} test views to {out}")


@commands.command("synth")
@arg.reports_bad_input
@with_options(config_options(SynthJob, skip=("config",)), config_options(SynthConfig))
def synth_command(
    models: Annotated[Path | None, typer.Option(
        help="Folder of obj_XXXXXX.ply models (mm) [+ models_info.json].", metavar="FOLDER")
    ] = None,
    objects: Annotated[str | None, typer.Option(help="'builtin': the built-in objects.")] = None,
    workers: Annotated[int, typer.Option(min=1, help="Rendering processes.")] = 1,
    **options,
) -> None:  # fmt: skip
    """Render a synthetic BOP dataset (resumable; the same seed gives the same files)."""
    from ncf.app.commands import synthesize

    if (models is None) == (objects is None):
        raise arg.fail("give exactly one of --models FOLDER or --objects builtin")
    if objects is not None and objects != "builtin":
        raise arg.fail(f"--objects: only 'builtin' is known, got {objects!r}")
    job = build(SynthJob, options, config=build(SynthConfig, options))
    with Progress(f"synth {job.split}", "img", job.num_images) as bar:
        typer.echo(synthesize(job, models, workers, bar.update))


@commands.command("objects")
@arg.reports_bad_input
def objects_command(
    out: Annotated[Path, typer.Option(help="Models folder to write.", metavar="FOLDER")],
    force: Annotated[bool, typer.Option(help="Write into a non-empty folder.")] = False,
) -> None:
    """Write the built-in object set as a BOP models folder (PLY + models_info.json)."""
    from ncf.synth.objects import write_builtin_models

    if out.exists() and any(out.iterdir()) and not force:
        raise arg.fail(f"{out}: folder exists and is not empty (--force writes into it)")
    typer.echo(write_builtin_models(out))


@commands.command("photos")
@arg.reports_bad_input
def photos_command(
    out: Annotated[Path | None, typer.Option(
        help="Folder to write (default: photos in ncf's cache, $NCF_CACHE or ~/.cache/ncf).",
        metavar="FOLDER")] = None,
) -> None:  # fmt: skip
    """Fetch photographs and textures from Debian's packages (apt-get download, ~170 MB) for
    `ncf synth --backgrounds FOLDER`; each package's licence beside its images."""
    from ncf.synth.photo_packages import fetch, photos_folder

    folder = out or photos_folder()
    counts = fetch(folder, say=lambda line: typer.echo(line, err=True))
    typer.echo(f"{sum(counts.values())} images in {folder}: use ncf synth --backgrounds {folder}")


@commands.command("preview")
@arg.reports_bad_input
def preview_command(
    dataset: arg.Folder,
    split: Annotated[str, typer.Option(help="Split folder.")],
    out: Annotated[Path, typer.Option(help="PNG file to write.", metavar="PNG")],
    count: Annotated[int, typer.Option(min=1, help="Images to show.")] = 8,
    columns: Annotated[int, typer.Option(min=1, help="Images per row.")] = 2,
) -> None:
    """Draw a grid of a split's images next to their GT masks (PNG)."""
    from ncf.viz.preview import preview_grid, write_preview

    grid = preview_grid(dataset, split, count=count, columns=columns)
    write_preview(out, grid)
    typer.echo(f"wrote {out} ({grid.shape[1]}×{grid.shape[0]})")
