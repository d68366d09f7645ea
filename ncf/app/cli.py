"""The ``ncf`` command line: parse options, call the library, print.

Options that are config fields are generated from :mod:`ncf.config` (:mod:`ncf.app.options`).
Bad input gives one line on stderr naming the file or option and the field, and exit code 2.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from ncf import __version__
from ncf.app.options import build, config_options, parse_pair, with_options
from ncf.app.progress import Progress
from ncf.config import InferenceConfig, TrainConfig
from ncf.errors import DataError
from ncf.synth.scene import SynthConfig
from ncf.synth.writer import SynthJob

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Neural Correspondence Field: 6DoF object pose from one RGB image, BOP datasets.",
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"ncf {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:  # fmt: skip
    """Neural Correspondence Field: 6DoF object pose from one RGB image, BOP datasets."""


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def reports_bad_input(command: Callable) -> Callable:
    """Turns DataError into a one-line message on stderr and exit code 2 (no traceback)."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except DataError as err:
            raise _fail(str(err)) from None

    return wrapper


def _intrinsics(text: str):
    import numpy as np

    values = [v for v in text.split(",")]
    try:
        fx, fy, cx, cy = (float(v) for v in values)
    except ValueError:
        raise DataError("--K", None, f"expected fx,fy,cx,cy, got {text!r}") from None
    if not all(np.isfinite([fx, fy, cx, cy])) or fx <= 0 or fy <= 0:
        raise DataError("--K", None, f"need finite numbers and positive focal lengths: {text!r}")
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _depth_range(text: str | None):
    return None if text is None else parse_pair("depth_range", text, tuple[float, float])


Folder = Annotated[Path, typer.Argument(help="BOP dataset folder.", metavar="DATASET")]
DepthRange = Annotated[str | None, typer.Option(
    help="NEAR,FAR camera Z to search, mm (default: the run's training range).",
    metavar="NEAR,FAR")]  # fmt: skip
ObjId = Annotated[int | None, typer.Option(help="The object (default: the run's first).")]
Image = Annotated[Path | None, typer.Option(help="An RGB image instead of a dataset.")]
Intrinsics = Annotated[str | None, typer.Option("--K", help="fx,fy,cx,cy of --image, pixels.",
                                                metavar="FX,FY,CX,CY")]  # fmt: skip
Runs = Annotated[list[Path], typer.Option(
    "--run", help="Run folder of `ncf train`; repeat for several (one estimator per object).",
    metavar="RUN")]  # fmt: skip


@app.command("check-dataset")
@reports_bad_input
def check_dataset_command(
    path: Folder,
    split: Annotated[str | None, typer.Option(help="Check only this split.")] = None,
    max_problems: Annotated[int, typer.Option(help="Print at most this many problems.")] = 50,
) -> None:
    """Validate a BOP dataset and print a summary; exit code 2 if anything is wrong."""
    from ncf.bop.check import check_dataset, format_report

    report = check_dataset(path, split=split, progress=Progress.factory("check", unit="scene"))
    typer.echo(format_report(report))
    if not report.ok:
        for line in report.problems[:max_problems]:
            typer.echo(f"error: {line}", err=True)
        if len(report.problems) > max_problems:
            typer.echo(f"error: ... and {len(report.problems) - max_problems} more", err=True)
        raise typer.Exit(code=2)


@app.command("toy-dataset")
@reports_bad_input
def toy_dataset_command(
    out: Annotated[Path, typer.Argument(help="Folder to write the dataset to.", metavar="OUT")],
    images: Annotated[int, typer.Option(min=1, help="Number of test views.")] = 3,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
) -> None:
    """Write a tiny complete BOP dataset (two procedural objects, a few views)."""
    from ncf.synth.toy import write_toy_dataset

    if out.exists() and any(out.iterdir()):
        raise _fail(f"{out}: folder exists and is not empty")
    write_toy_dataset(out, num_images=images, seed=seed)
    typer.echo(f"wrote a toy BOP dataset with {images} test views to {out}")


@app.command("synth")
@reports_bad_input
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
    from ncf.synth.writer import synthesize

    if (models is None) == (objects is None):
        raise _fail("give exactly one of --models FOLDER or --objects builtin")
    if objects is not None and objects != "builtin":
        raise _fail(f"--objects: only 'builtin' is known, got {objects!r}")
    config = build(SynthConfig, options)
    job = build(SynthJob, options, config=config)
    with Progress(f"synth {job.split}", "img", job.num_images) as bar:
        counts = synthesize(job, models, workers=workers, progress=bar.update)
    resumed = f" (kept {counts['resumed_images']} finished)" if counts["resumed_images"] else ""
    typer.echo(f"wrote {counts['images']} images in {counts['scenes']} scenes to "
               f"{job.out / job.split}{resumed}")  # fmt: skip


@app.command("objects")
@reports_bad_input
def objects_command(
    out: Annotated[Path, typer.Option(help="Models folder to write.", metavar="FOLDER")],
    force: Annotated[bool, typer.Option(help="Write into a non-empty folder.")] = False,
) -> None:
    """Write the built-in object set as a BOP models folder (PLY + models_info.json)."""
    from ncf.synth.objects import builtin_objects, write_models

    if out.exists() and any(out.iterdir()) and not force:
        raise _fail(f"{out}: folder exists and is not empty (--force writes into it)")
    objs = builtin_objects()
    write_models(out, {i: o.mesh for i, o in objs.items()}, {i: o.info for i, o in objs.items()})
    for obj_id, o in objs.items():
        typer.echo(f"obj {obj_id}: {o.name:7s} diameter {o.info.diameter:6.1f} mm -> {out}")


@app.command("preview")
@reports_bad_input
def preview_command(
    dataset: Folder,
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


@app.command("evaluate")
@reports_bad_input
def evaluate_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder (with models_eval/).")],
    results: Annotated[Path, typer.Option(help="BOP19 results CSV (METHOD_DATASET-SPLIT.csv).")],
    out: Annotated[Path, typer.Option(help="Folder for scores, tables and errors.")],
    split: Annotated[str | None, typer.Option(
        help="Split folder (default: from the results file name, e.g. test).")] = None,
    targets: Annotated[Path | None, typer.Option(
        help="Targets file (default: DATASET/test_targets_bop19.json).")] = None,
    errors: Annotated[str, typer.Option(help="Comma-separated error types.")] = "vsd,mssd,mspd",
    dataset_name: Annotated[str | None, typer.Option(
        help="BOP dataset name for image size and VSD δ (default: from the file name).")] = None,
) -> None:  # fmt: skip
    """BOP'19 scores of a results file, identical to bop_toolkit's eval_bop19_pose.py."""
    from ncf.eval.evaluate import evaluate_to_folder, markdown_table

    with Progress("evaluate", "img") as bar:
        ev, folder = evaluate_to_folder(dataset, results, out, split, targets, errors,
                                        dataset_name, bar.update)  # fmt: skip
    for note in ev.notes:
        typer.echo(f"note: {note}", err=True)
    for key, value in ev.scores.items():
        typer.echo(f"{key:34s} {value:.4f}")
    typer.echo("\nper object:\n" + markdown_table(ev.per_object))
    typer.echo("per visible fraction:\n" + markdown_table(ev.per_visibility))
    typer.echo(f"wrote {folder / 'scores_bop19.json'}")


@app.command("analyze")
@reports_bad_input
def analyze_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder.")],
    results: Annotated[list[Path], typer.Option(help="Results CSV; repeat for several methods.")],
    out: Annotated[Path, typer.Option(help="Folder for the tables, JSON and analysis.png.")],
    split: Annotated[str, typer.Option(help="Split folder.")] = "test",
    correspondences: Annotated[Path | None, typer.Option(
        help="Folder of SCENE_IM_OBJ.safetensors correspondences.")] = None,
    targets: Annotated[Path | None, typer.Option(help="Targets file.")] = None,
) -> None:  # fmt: skip
    """The paper's occlusion analyses: MSSD and correspondence inliers against visibility, and
    per-object AR of several methods (Table 2 layout)."""
    from ncf.app.commands import analyze

    table, notes = analyze(dataset, results, out, split, correspondences, targets)
    for note in notes:
        typer.echo(f"note {note}", err=True)
    typer.echo("per-object AR:\n" + table)
    typer.echo(f"wrote {out / 'analysis.png'}")


@app.command("info")
def info_command(
    preset: Annotated[str, typer.Option(help="A preset of ncf.config.PRESETS.")] = "paper",
) -> None:
    """Print a preset's network sizes: parameters, GFLOPs per image and per 1,000 points."""
    from ncf.models.info import describe

    try:
        typer.echo(describe(preset))
    except KeyError as error:
        raise _fail(f"--preset: {error.args[0]}") from None


@app.command("train")
@reports_bad_input
@with_options(config_options(TrainConfig))
def train_command(
    resume: Annotated[bool, typer.Option(help="Continue the run in --out.")] = False,
    **options,
) -> None:
    """Train a method for one object (full image) or several (zoom presets); DDP under
    torchrun."""
    from ncf.training.loop import train

    cfg = build(TrainConfig, options)
    with Progress("train", "step", None if cfg.epochs else cfg.steps) as bar:
        logs = train(cfg, resume=resume, progress=bar.step)
    if logs:
        last = logs[-1]
        typer.echo(f"step {last.step}: loss {last.loss:.4f} (coords {last.coords:.4f}, "
                   f"sdf {last.sdf:.4f}) in {last.seconds:.0f} s; run in {cfg.out}")  # fmt: skip
    else:
        typer.echo(f"nothing to do: {cfg.out} has already reached step {cfg.steps}")


@app.command("estimate")
@reports_bad_input
@with_options(config_options(InferenceConfig))
def estimate_command(
    run: Runs,
    dataset: Annotated[Path | None, typer.Option(help="BOP dataset folder.")] = None,
    split: Annotated[str, typer.Option(help="Split to estimate.")] = "test",
    targets: Annotated[Path | None, typer.Option(help="Targets JSON.")] = None,
    out: Annotated[Path | None, typer.Option(help="Results CSV (BOP19) to write.")] = None,
    image: Image = None,
    K: Intrinsics = None,
    obj_id: ObjId = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="JSON of --image.")] = None,
    overlay: Annotated[Path | None, typer.Option(help="PNG of --image with the pose.")] = None,
    depth_range: DepthRange = None,
    detections: Annotated[str | None, typer.Option(
        help="Zoom-mode runs: a BOP detections JSON, or 'gt' (GT boxes: an oracle).")] = None,
    save_correspondences: Annotated[Path | None, typer.Option(
        help="Folder for correspondences (for `ncf analyze`).")] = None,
    strict: Annotated[bool, typer.Option(
        help="Refuse a dataset whose models differ from the runs'.")] = False,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
    **options,
) -> None:  # fmt: skip
    """Estimate poses: every target of a BOP split (→ results CSV) or one image (→ JSON)."""
    from ncf.app import commands

    estimators = commands.load_estimators(run, device, build(InferenceConfig, options))
    near_far = _depth_range(depth_range)
    if image is not None:
        if dataset is not None or K is None or json_out is None:
            raise _fail("--image needs --K and --json (and no --dataset)")
        estimator = next(iter(estimators.values()))
        obj = estimator.obj_ids[0] if obj_id is None else obj_id
        found = commands.estimate_image(estimator, image, _intrinsics(K), obj, json_out,
                                        overlay, near_far)  # fmt: skip
        best = found[0]
        status = f"{best.num_inliers} inliers" if best.has_pose else best.reason
        typer.echo(f"obj {obj}: {status} in {best.timings.get('total', 0):.2f} s → {json_out}")
        return
    if dataset is None or out is None:
        raise _fail("give --dataset and --out (or --image, --K and --json)")
    from ncf.bop import BopDataset
    from ncf.inference.split import estimate_split

    data = BopDataset(dataset)
    for obj in sorted(estimators):
        warning = commands.check_model(estimators[obj], data, obj, strict)
        if warning:
            typer.echo(f"warning: {warning}", err=True)
    source = commands.detection_source(detections, data, split, set(estimators))
    with Progress("estimate", "image") as bar:
        summary = estimate_split(estimators, dataset, split, out, targets, near_far,
                                 save_correspondences, bar.update, source)  # fmt: skip
    resumed = f" ({summary.skipped_images} done before)" if summary.skipped_images else ""
    typer.echo(f"{summary.estimates} estimates for {summary.images} images{resumed}, "
               f"median {summary.seconds_per_image:.2f} s per image → {out}")  # fmt: skip


@app.command("visualize")
@reports_bad_input
def visualize_command(
    run: Annotated[Path, typer.Option(help="Run folder of `ncf train`.")],
    out: Annotated[Path, typer.Option(help="Folder for the pictures.")],
    dataset: Annotated[Path | None, typer.Option(help="BOP dataset (+ scene, image).")] = None,
    split: Annotated[str, typer.Option(help="Split of --dataset.")] = "test",
    scene_id: Annotated[int | None, typer.Option(help="Scene of --dataset.")] = None,
    im_id: Annotated[int | None, typer.Option(help="Image of --dataset.")] = None,
    obj_id: ObjId = None,
    image: Image = None,
    K: Intrinsics = None,
    depth_range: DepthRange = None,
) -> None:  # fmt: skip
    """Pictures of one estimate: pose overlay, coloured correspondences, reconstructed mesh."""
    from ncf.app import commands
    from ncf.methods.registry import load_estimator

    estimator = load_estimator(run)
    near_far = _depth_range(depth_range)
    if dataset is not None:
        if scene_id is None or im_id is None:
            raise _fail("--dataset needs --scene-id and --im-id")
        figures = commands.visualize_view(estimator, out, dataset, split, scene_id, im_id,
                                          obj_id, near_far)  # fmt: skip
    else:
        if image is None or K is None:
            raise _fail("give --dataset/--scene-id/--im-id, or --image with --K")
        figures = commands.visualize_image(estimator, out, image, _intrinsics(K), obj_id,
                                           near_far)  # fmt: skip
    for name, path in figures.files.items():
        typer.echo(f"{name:16s} {path}")


@app.command("demo")
@reports_bad_input
def demo_command(
    out: Annotated[Path, typer.Option(help="Output folder (data, results, report.html).")] = Path(
        "outputs/demo"),
    train: Annotated[bool, typer.Option(help="Retrain every model from scratch first.")] = False,
    runs: Annotated[Path | None, typer.Option(
        help="Use the runs in this folder instead of the shipped ones.")] = None,
    workers: Annotated[int, typer.Option(min=1, help="Rendering processes.")] = 2,
) -> None:  # fmt: skip
    """The whole method on the built-in objects: synthesise an occluded test split, estimate
    with NCF and both baselines, evaluate (BOP), analyse occlusion, write report.html."""
    from ncf.app.demo import run_demo

    run_demo(out, train=train, runs_dir=runs, workers=workers, say=typer.echo,
             progress_factory=Progress.factory)  # fmt: skip


def main() -> None:
    app()
