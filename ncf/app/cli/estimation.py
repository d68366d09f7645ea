"""``ncf`` commands that use trained runs: estimate, detect, visualize, and a run's test-time
defaults; the work is :mod:`ncf.app.commands`' (one :class:`~ncf.app.commands.EstimateJob`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from ncf.app import arguments as arg
from ncf.app.options import build, check_number, config_options, given_fields, with_options
from ncf.app.progress import Progress
from ncf.config import Device, InferenceConfig, ZoomConfig
from ncf.config.bounds import bounds_of

commands = typer.Typer()
"""The commands that use runs; :mod:`ncf.app.cli` adds them to ``ncf``."""


ZOOM_TEST_TIME = config_options(
    ZoomConfig,
    prefix="zoom__",
    overrides=True,
    only=frozenset(f.name for f in dataclasses.fields(ZoomConfig) if f.metadata.get("test_time")),
)
"""``--zoom-depth-extent``, ``--zoom-cells``, ``--ray-band``: a zoom-mode run's test-time
settings (None: the run's)."""


@commands.command("estimate")
@arg.reports_bad_input
@with_options(config_options(InferenceConfig), ZOOM_TEST_TIME)
def estimate_command(
    run: arg.Runs,
    dataset: arg.DatasetOption = None,
    split: arg.Split = "test",
    targets: arg.Targets = None,
    out: Annotated[Path | None, typer.Option(help="Results CSV (BOP19) to write.")] = None,
    image: arg.Image = None,
    K: arg.Intrinsics = None,
    models: arg.Models = None,
    obj_id: arg.ObjId = None,
    box: arg.Box = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="JSON of --image.")] = None,
    overlay: Annotated[Path | None, typer.Option(help="PNG of --image with the pose.")] = None,
    depth_range: arg.DepthRange = None,
    detections: arg.Detections = None,
    save_correspondences: arg.SaveCorrespondences = None,
    strict: arg.Strict = False,
    device: Annotated[Device, typer.Option(help="auto, cpu or cuda.")] = "auto",
    **options,
) -> None:  # fmt: skip
    """Estimate poses: every target of a BOP split (→ results CSV) or one image (→ JSON)."""
    from ncf.app.commands import EstimateJob, estimate

    job = EstimateJob(tuple(run), dataset=dataset, split=split, targets=targets, image=image,
                      obj_id=obj_id, depth_range=arg.depth_range(depth_range),
                      detections=detections, correspondences=save_correspondences,
                      overlay=overlay, strict=strict, device=device, models=models,
                      config=build(InferenceConfig, options),
                      zoom=given_fields(ZoomConfig, options, "zoom__"))  # fmt: skip
    if image is not None:
        if dataset is not None or K is None or json_out is None:
            raise arg.fail("--image needs --K and --json (and no --dataset)")
        job = dataclasses.replace(job, out=json_out, K=arg.intrinsics(K),
                                  box=arg.box(box) if box is not None else None)  # fmt: skip
        typer.echo(estimate(job)[0])
        return
    if dataset is None or out is None:
        raise arg.fail("give --dataset and --out (or --image, --K and --json)")
    with Progress("estimate", "image") as bar:
        lines = estimate(dataclasses.replace(job, out=out), bar.update)
    for line in lines:
        typer.echo(line, err=line.startswith("warning"))


@commands.command("detect")
@arg.reports_bad_input
def detect_command(
    run: Annotated[Path, typer.Option(help="Detector run folder (`ncf train --method detector`).")],
    out: Annotated[Path, typer.Option(help="BOP detections JSON to write.")],
    dataset: arg.DatasetOption = None,
    split: arg.Split = "test",
    image: arg.Image = None,
    models: arg.Models = None,
    threshold: arg.Threshold = None,
    device: Annotated[Device, typer.Option(help="auto, cpu or cuda.")] = "auto",
) -> None:  # fmt: skip
    """2D detections of the run's objects: every image of a split, or one image (BOP JSON)."""
    from ncf.app.commands import EstimateJob, detect

    if (dataset is None) == (image is None):
        raise arg.fail("give --dataset (a split) or --image")
    if threshold is not None:
        check_number(threshold, "--threshold", bounds_of(InferenceConfig, "detection_threshold"))
    job = EstimateJob((run,), out, dataset=dataset, split=split, image=image, device=device,
                      models=models,
                      config=InferenceConfig(detection_threshold=threshold))  # fmt: skip
    with Progress("detect", "image") as bar:
        count, images = detect(job, bar.update)
    typer.echo(f"{count} detections in {images} images → {out}")


@commands.command("visualize")
@arg.reports_bad_input
def visualize_command(
    run: Annotated[Path, typer.Option(help="Run folder of `ncf train`.")],
    out: Annotated[Path, typer.Option(help="Folder for the pictures.")],
    dataset: Annotated[Path | None, typer.Option(help="BOP dataset (+ scene, image).")] = None,
    split: Annotated[str, typer.Option(help="Split of --dataset.")] = "test",
    scene_id: Annotated[int | None, typer.Option(help="Scene of --dataset.")] = None,
    im_id: Annotated[int | None, typer.Option(help="Image of --dataset.")] = None,
    obj_id: arg.ObjId = None,
    image: arg.Image = None,
    K: arg.Intrinsics = None,
    models: arg.Models = None,
    depth_range: arg.DepthRange = None,
) -> None:  # fmt: skip
    """Pictures of one estimate: pose overlay, coloured correspondences, reconstructed mesh."""
    from ncf.app.commands import EstimateJob, visualize

    job = EstimateJob((run,), out, dataset=dataset, split=split, scene_id=scene_id, im_id=im_id,
                      obj_id=obj_id, image=image, depth_range=arg.depth_range(depth_range),
                      models=models)  # fmt: skip
    if dataset is not None:
        if scene_id is None or im_id is None:
            raise arg.fail("--dataset needs --scene-id and --im-id")
    elif image is None or K is None:
        raise arg.fail("give --dataset/--scene-id/--im-id, or --image with --K")
    else:
        job = dataclasses.replace(job, K=arg.intrinsics(K))
    for name, path in visualize(job).files.items():
        typer.echo(f"{name:16s} {path}")


@commands.command("defaults")
@arg.reports_bad_input
@with_options(ZOOM_TEST_TIME)
def defaults_command(
    run: Annotated[Path, typer.Argument(help="A zoom-mode run folder.", metavar="RUN")],
    **options,
) -> None:  # fmt: skip
    """Print a run's test-time defaults, or store others chosen on a tuning split (every
    command that loads the run uses them; an `ncf estimate` option still overrides them)."""
    from ncf.runs import Run

    changes = given_fields(ZoomConfig, options, "zoom__")
    loaded = Run.read(run)
    try:
        loaded = loaded.with_test_defaults(**changes) if changes else loaded
    except ValueError as error:
        raise arg.fail(str(error)) from None
    zoom = loaded.model.zoom
    if zoom is None:
        raise arg.fail(f"{run}: a full-image run has no zoom defaults")
    band = f"{zoom.ray_band:g} voxels" if zoom.ray_band > 0 else "none"
    typer.echo(f"{run}: ray band {band}; query voxel diameter / {zoom.cells}; "
               f"depth ± {zoom.depth_extent:g} radii")  # fmt: skip
