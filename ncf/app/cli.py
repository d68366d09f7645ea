"""The ``ncf`` command line: parse options, call the library, print.

Bad input gives one line on stderr naming the file and the field, and exit code 2.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer
from tqdm import tqdm

from ncf.errors import DataError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Neural Correspondence Field: 6DoF object pose from one RGB image, BOP datasets.",
)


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


def _progress(items, desc: str):
    return tqdm(items, desc=desc, unit="scene", disable=not sys.stderr.isatty(), leave=False)


@app.command("check-dataset")
@reports_bad_input
def check_dataset_command(
    path: Annotated[Path, typer.Argument(help="BOP dataset folder (holds models/, test/, ...).")],
    split: Annotated[
        str | None, typer.Option(help="Check only this split folder, e.g. test or train_pbr.")
    ] = None,
    max_problems: Annotated[int, typer.Option(help="Print at most this many problems.")] = 50,
) -> None:
    """Validate a BOP dataset and print a summary; exit code 2 if anything is wrong."""
    from ncf.bop.check import check_dataset

    report = check_dataset(path, split=split, progress=_progress)
    typer.echo(format_report(report))
    if not report.ok:
        for line in report.problems[:max_problems]:
            typer.echo(f"error: {line}", err=True)
        hidden = len(report.problems) - max_problems
        if hidden > 0:
            typer.echo(f"error: ... and {hidden} more problems", err=True)
        raise typer.Exit(code=2)


def format_report(report) -> str:
    """The human-readable summary of a :class:`ncf.bop.check.DatasetReport`."""
    ids = ", ".join(str(i) for i in report.obj_ids) or "none"
    folders = ", ".join(report.model_folders) or "-"
    lines = [
        f"dataset   {report.root}",
        f"models    {len(report.obj_ids)} objects ({ids}) in {folders}",
    ]
    for s in report.splits:
        lines.append(
            f"split     {s.name}: {s.scenes} scenes, {s.images} images, {s.instances} instances"
        )
        lines.append(
            f"          depth for {s.images_with_depth}/{s.images} images; masks for "
            f"{s.instances_with_mask}/{s.instances} (visible: {s.instances_with_mask_visib}); "
            f"scenes without scene_gt: {s.scenes_without_gt}, without scene_gt_info: "
            f"{s.scenes_without_gt_info}"
        )
        if s.visib_hist.sum():
            peak = max(int(s.visib_hist.max()), 1)
            lines.append("          visib_fract histogram:")
            for i, count in enumerate(s.visib_hist):
                bar = "#" * round(30 * count / peak)
                lines.append(f"            {i / 10:.1f}-{(i + 1) / 10:.1f} {count:7d} {bar}")
    lines.append("status    " + ("ok" if report.ok else f"{len(report.problems)} problem(s)"))
    return "\n".join(lines)


@app.command("toy-dataset")
@reports_bad_input
def toy_dataset_command(
    out: Annotated[Path, typer.Argument(help="Folder to write the dataset to.")],
    images: Annotated[int, typer.Option(min=1, help="Number of test views.")] = 3,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
) -> None:
    """Write a tiny complete BOP dataset (two procedural objects, a few views)."""
    from ncf.synth.toy import write_toy_dataset

    if out.exists() and any(out.iterdir()):
        raise _fail(f"{out}: folder exists and is not empty")
    write_toy_dataset(out, num_images=images, seed=seed)
    typer.echo(f"wrote a toy BOP dataset with {images} test views to {out}")


def _pair(text: str, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise _fail(f"--{name}: expected two numbers NEAR,FAR, got {text!r}") from None
    if not 0 < lo < hi:
        raise _fail(f"--{name}: need 0 < NEAR < FAR, got {lo:g},{hi:g}")
    return lo, hi


@app.command("synth")
@reports_bad_input
def synth_command(
    out: Annotated[Path, typer.Option(help="Dataset folder to write (or resume).")],
    split: Annotated[str, typer.Option(help="Split folder name, e.g. train_synth or test.")],
    num_images: Annotated[int, typer.Option(min=1, help="Number of images in the split.")],
    models: Annotated[
        Path | None, typer.Option(help="Folder of obj_XXXXXX.ply models (mm) [+ models_info.json].")
    ] = None,
    objects: Annotated[
        str | None, typer.Option(help="'builtin' for the built-in object set.")
    ] = None,
    obj_ids: Annotated[
        str | None, typer.Option(help="Comma-separated target obj_ids (default: all models).")
    ] = None,
    width: Annotated[int, typer.Option(min=16)] = 640,
    height: Annotated[int, typer.Option(min=16)] = 480,
    depth_range: Annotated[
        str, typer.Option(help="NEAR,FAR camera distance of the targets in mm.")
    ] = "500,1200",
    seed: Annotated[int, typer.Option()] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Rendering processes.")] = 1,
    backgrounds: Annotated[
        Path | None, typer.Option(help="Folder of photos for background crops.")
    ] = None,
    rgb_format: Annotated[str, typer.Option(help="jpg or png.")] = "jpg",
    scene_size: Annotated[int, typer.Option(min=1, help="Images per scene folder.")] = 1000,
    jitter_camera: Annotated[
        bool, typer.Option(help="Randomise the intrinsics per image.")
    ] = False,
    supersample: Annotated[int, typer.Option(min=1, max=4, help="Anti-aliasing samples/axis.")] = 1,
) -> None:
    """Render a synthetic BOP dataset (resumable; the same seed gives the same files)."""
    from ncf.synth.scene import SynthConfig
    from ncf.synth.writer import SynthJob, synthesize

    if (models is None) == (objects is None):
        raise _fail("give exactly one of --models DIR or --objects builtin")
    if objects is not None and objects != "builtin":
        raise _fail(f"--objects: only 'builtin' is known, got {objects!r}")
    if rgb_format not in ("jpg", "png"):
        raise _fail(f"--rgb-format: jpg or png, got {rgb_format!r}")
    ids = None
    if obj_ids:
        try:
            ids = tuple(int(v) for v in obj_ids.split(","))
        except ValueError:
            raise _fail(f"--obj-ids: expected comma-separated integers, got {obj_ids!r}") from None
    config = SynthConfig(
        width=width,
        height=height,
        depth_range=_pair(depth_range, "depth-range"),
        jitter_camera=jitter_camera,
        supersample=supersample,
    )
    job = SynthJob(
        out=out, split=split, num_images=num_images, config=config, obj_ids=ids, seed=seed,
        scene_size=scene_size, rgb_format=rgb_format, backgrounds=backgrounds,
    )  # fmt: skip
    bar = tqdm(total=num_images, desc=f"synth {split}", unit="img", disable=not sys.stderr.isatty())

    def progress(done: int) -> None:
        bar.update(done - bar.n)

    try:
        counts = synthesize(job, models, workers=workers, progress=progress)
    finally:
        bar.close()
    typer.echo(
        f"wrote {counts['images']} images in {counts['scenes']} scenes to {out / split}"
        + (f" (kept {counts['resumed_images']} finished)" if counts["resumed_images"] else "")
    )


@app.command("objects")
@reports_bad_input
def objects_command(
    out: Annotated[Path, typer.Option(help="Models folder to write.")],
) -> None:
    """Write the built-in object set as a BOP models folder (PLY + models_info.json)."""
    from ncf.synth.objects import builtin_objects, write_models

    objs = builtin_objects()
    write_models(out, {i: o.mesh for i, o in objs.items()}, {i: o.info for i, o in objs.items()})
    for obj_id, o in objs.items():
        typer.echo(f"obj {obj_id}: {o.name:7s} diameter {o.info.diameter:6.1f} mm -> {out}")


@app.command("preview")
@reports_bad_input
def preview_command(
    dataset: Annotated[Path, typer.Argument(help="BOP dataset folder.")],
    split: Annotated[str, typer.Option(help="Split folder.")],
    out: Annotated[Path, typer.Option(help="PNG file to write.")],
    count: Annotated[int, typer.Option(min=1)] = 8,
    columns: Annotated[int, typer.Option(min=1)] = 2,
) -> None:
    """Draw a grid of a split's images next to their GT masks (PNG)."""
    from ncf.viz.preview import preview_grid, write_preview

    try:
        grid = preview_grid(dataset, split, count=count, columns=columns)
    except ValueError as err:
        raise _fail(str(err)) from None
    write_preview(out, grid)
    typer.echo(f"wrote {out} ({grid.shape[1]}×{grid.shape[0]})")


@app.command("evaluate")
@reports_bad_input
def evaluate_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder (with models_eval/).")],
    results: Annotated[Path, typer.Option(help="BOP19 results CSV (METHOD_DATASET-SPLIT.csv).")],
    out: Annotated[Path, typer.Option(help="Folder for scores_bop19.json, tables, errors.")],
    split: Annotated[str, typer.Option(help="Split folder with the test images.")] = "test",
    targets: Annotated[
        Path | None, typer.Option(help="Targets file (default: DATASET/test_targets_bop19.json).")
    ] = None,
    errors: Annotated[str, typer.Option(help="Comma-separated error types.")] = "vsd,mssd,mspd",
    dataset_name: Annotated[
        str | None,
        typer.Option(
            help="BOP dataset name for image size and VSD δ (default: from the file name)."
        ),
    ] = None,
) -> None:
    """BOP'19 scores of a results file, identical to bop_toolkit's eval_bop19_pose.py."""
    from ncf.eval.evaluate import evaluate, markdown_table, write_evaluation

    kinds = [e.strip() for e in errors.split(",") if e.strip()]
    unknown = [e for e in kinds if e not in ("vsd", "mssd", "mspd")]
    if unknown:
        raise _fail(f"--errors: BOP'19 scores need vsd, mssd or mspd; got {', '.join(unknown)}")
    bar = tqdm(desc="evaluate", unit="img", disable=not sys.stderr.isatty())

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        ev = evaluate(dataset, split, results, targets, kinds, dataset_name, progress)
    finally:
        bar.close()
    write_evaluation(out, ev)
    for note in ev.notes:
        typer.echo(f"note: {note}", err=True)
    for key, value in ev.scores.items():
        typer.echo(f"{key:34s} {value:.4f}")
    typer.echo("\nper object:\n" + markdown_table(ev.per_object))
    typer.echo("per visible fraction:\n" + markdown_table(ev.per_visibility))
    typer.echo(f"wrote {out / 'scores_bop19.json'}")


@app.command("analyze")
@reports_bad_input
def analyze_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder.")],
    results: Annotated[list[Path], typer.Option(help="Results CSV; repeat for several methods.")],
    out: Annotated[Path, typer.Option(help="Folder for the tables, JSON and analysis.png.")],
    split: Annotated[str, typer.Option()] = "test",
    correspondences: Annotated[
        Path | None, typer.Option(help="Folder of SCENE_IM_OBJ.safetensors correspondences.")
    ] = None,
    targets: Annotated[Path | None, typer.Option(help="Targets file.")] = None,
) -> None:
    """The paper's occlusion analyses: MSSD and correspondence inliers against visibility, and
    per-object AR of several methods (Table 2 layout)."""
    from ncf.bop import BopDataset
    from ncf.bop.files import save_json, write_text
    from ncf.eval import analysis
    from ncf.eval.evaluate import evaluate, markdown_table
    from ncf.eval.params import parse_result_filename

    evaluations = {}
    for path in results:
        try:
            method = parse_result_filename(path.name)[0]
        except ValueError:
            method = path.stem
        evaluations[method] = evaluate(dataset, split, path, targets)
        for note in evaluations[method].notes:
            typer.echo(f"note ({method}): {note}", err=True)
    diameters = {i: m.diameter for i, m in BopDataset(dataset).models_info("models_eval").items()}
    table = analysis.ar_table(evaluations)
    mssd = analysis.mssd_by_visibility(evaluations, diameters)
    inliers = None
    if correspondences is not None:
        inliers = analysis.inlier_fractions(dataset, split, correspondences)
        save_json(out / "inliers_by_visibility.json", inliers.__dict__)
    save_json(out / "ar_table.json", table)
    write_text(out / "ar_table.md", markdown_table(table))
    save_json(out / "mssd_by_visibility.json", {"bins": analysis.bin_labels(), **mssd})
    analysis.plot(out / "analysis.png", inliers, mssd)
    typer.echo("per-object AR:\n" + markdown_table(table))
    typer.echo(f"wrote {out / 'analysis.png'}")


@app.command("info")
def info_command(
    preset: Annotated[str, typer.Option(help="paper, small or tiny.")] = "paper",
) -> None:
    """Print a preset's network sizes: parameters, GFLOPs per image and per 1,000 points."""
    from ncf.config import PRESETS
    from ncf.models.info import model_info

    if preset not in PRESETS:
        raise _fail(f"--preset: unknown {preset!r}; choose from {', '.join(PRESETS)}")
    cfg = PRESETS[preset]
    info = model_info(cfg)
    enc, cam = cfg.encoder, cfg.camera
    typer.echo(f"preset {preset}: reference camera {cam.width}×{cam.height}, f = {cam.focal:g} px")
    typer.echo(
        f"  features F: {enc.stacks} stacks × depth {enc.depth}, {enc.channels} channels — "
        f"{info.encoder_parameters / 1e6:.2f} M parameters, "
        f"{info.encoder_gflops_per_image:.1f} GFLOPs per image"
    )
    typer.echo(
        f"  field f_NCF: {' → '.join(str(c) for c in (enc.channels + 1, *cfg.field.hidden, 4))} — "
        f"{info.field_parameters / 1e6:.2f} M parameters, "
        f"{info.field_gflops_per_1k_points:.2f} GFLOPs per 1,000 query points"
    )


@app.command("train")
@reports_bad_input
def train_command(
    dataset: Annotated[Path, typer.Option(help="BOP dataset folder.")],
    split: Annotated[str, typer.Option(help="Training split, e.g. train_synth or train_pbr.")],
    obj_id: Annotated[int, typer.Option(help="The object to train for.")],
    out: Annotated[Path, typer.Option(help="Run folder (weights, config, state, log).")],
    preset: Annotated[str, typer.Option(help="paper, small or tiny.")] = "small",
    method: Annotated[
        str, typer.Option(help="ncf, or the 2D-3D baselines bl-full / bl-visib.")
    ] = "ncf",
    depth_input: Annotated[
        str, typer.Option(help="standardized (default, learns faster) or raw (the paper's z/f).")
    ] = "standardized",
    steps: Annotated[int, typer.Option(min=1)] = 1000,
    epochs: Annotated[
        float | None, typer.Option(min=0.001, help="Train this many epochs instead of --steps.")
    ] = None,
    batch_size: Annotated[int, typer.Option(min=1)] = 4,
    lr: Annotated[float, typer.Option()] = 1e-4,
    optimizer: Annotated[str, typer.Option(help="rmsprop (the paper's) or adam.")] = "rmsprop",
    seed: Annotated[int, typer.Option()] = 0,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
    precision: Annotated[str, typer.Option(help="fp32 or bf16.")] = "fp32",
    resume: Annotated[bool, typer.Option(help="Continue the run in --out.")] = False,
    checkpoint_every: Annotated[int, typer.Option(min=1)] = 200,
    val_split: Annotated[
        str | None, typer.Option(help="Held-out split for validation errors (val.csv).")
    ] = None,
    val_every: Annotated[int, typer.Option(min=1)] = 200,
    workers: Annotated[int, typer.Option(min=0, help="DataLoader worker processes.")] = 0,
    roll_deg: Annotated[
        float,
        typer.Option(
            min=0.0,
            max=180.0,
            help="Camera-roll augmentation: ± this many degrees (0: none, the paper's).",
        ),
    ] = 0.0,
) -> None:
    """Train NCF for one object (RMSProp, lr 1e-4, batch 4; DDP under torchrun)."""
    from ncf.config import PRESETS
    from ncf.training.loop import TrainConfig, train

    if preset not in PRESETS:
        raise _fail(f"--preset: unknown {preset!r}; choose from {', '.join(PRESETS)}")
    if depth_input not in ("standardized", "raw"):
        raise _fail(f"--depth-input: standardized or raw, got {depth_input!r}")
    if method not in ("ncf", "bl-full", "bl-visib"):
        raise _fail(f"--method: ncf, bl-full or bl-visib, got {method!r}")
    if optimizer not in ("rmsprop", "adam"):
        raise _fail(f"--optimizer: rmsprop or adam, got {optimizer!r}")
    if precision not in ("fp32", "bf16"):
        raise _fail(f"--precision: fp32 or bf16, got {precision!r}")
    if device not in ("auto", "cpu", "cuda"):
        raise _fail(f"--device: auto, cpu or cuda, got {device!r}")
    cfg = TrainConfig(
        dataset=str(dataset), split=split, obj_id=obj_id, out=str(out), preset=preset,
        method=method, depth_input=depth_input, steps=steps, epochs=epochs,
        batch_size=batch_size, lr=lr, optimizer=optimizer, seed=seed, device=device,
        precision=precision, checkpoint_every=checkpoint_every, val_split=val_split,
        val_every=val_every, workers=workers, roll_deg=roll_deg,
    )  # fmt: skip
    bar = tqdm(total=None if epochs else steps, desc="train", unit="step",
               disable=not sys.stderr.isatty())  # fmt: skip

    def progress(log) -> None:
        bar.n = log.step
        bar.set_postfix(loss=f"{log.loss:.4f}", coords=f"{log.coords:.4f}", sdf=f"{log.sdf:.4f}")

    try:
        logs = train(cfg, resume=resume, progress=progress)
    finally:
        bar.close()
    if logs:
        last = logs[-1]
        typer.echo(f"step {last.step}: loss {last.loss:.4f} (coords {last.coords:.4f}, "
                   f"sdf {last.sdf:.4f}) in {last.seconds:.0f} s; run in {out}")  # fmt: skip
    else:
        typer.echo(f"nothing to do: {out} has already reached step {steps}")


def _intrinsics(text: str):
    import numpy as np

    try:
        fx, fy, cx, cy = (float(v) for v in text.split(","))
    except ValueError:
        raise _fail(f"--K: expected fx,fy,cx,cy, got {text!r}") from None
    if fx <= 0 or fy <= 0:
        raise _fail(f"--K: focal lengths must be positive, got {text!r}")
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


@app.command("estimate")
@reports_bad_input
def estimate_command(
    run: Annotated[
        list[Path], typer.Option(help="Run folder of `ncf train`; repeat, one per object.")
    ],
    dataset: Annotated[Path | None, typer.Option(help="BOP dataset folder.")] = None,
    split: Annotated[str, typer.Option(help="Split to estimate.")] = "test",
    targets: Annotated[
        Path | None,
        typer.Option(help="Targets JSON (default: the dataset's test_targets_bop19.json)."),
    ] = None,
    out: Annotated[Path | None, typer.Option(help="Results CSV (BOP19) to write.")] = None,
    image: Annotated[Path | None, typer.Option(help="One RGB image instead of a dataset.")] = None,
    K: Annotated[str | None, typer.Option("--K", help="fx,fy,cx,cy of --image, pixels.")] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Pose of --image as JSON.")
    ] = None,
    overlay: Annotated[
        Path | None, typer.Option(help="PNG of --image with the pose drawn on.")
    ] = None,
    model: Annotated[
        Path | None, typer.Option(help="PLY for --overlay (default: the run's dataset model).")
    ] = None,
    step_mm: Annotated[float, typer.Option(min=0.5, help="Query voxel edge, mm.")] = 10.0,
    levels: Annotated[
        int, typer.Option(min=0, max=4, help="Coarse-to-fine levels (0: dense, the paper).")
    ] = 0,
    iterations: Annotated[int, typer.Option(min=1, help="RANSAC hypotheses.")] = 200,
    early_stop: Annotated[
        float | None, typer.Option(help="RANSAC early stop at this confidence, e.g. 0.99.")
    ] = None,
    depth_range: Annotated[
        str | None, typer.Option(help="NEAR,FAR camera Z in mm (default: the split's GT range).")
    ] = None,
    save_correspondences: Annotated[
        Path | None, typer.Option(help="Folder for correspondences (for `ncf analyze`).")
    ] = None,
    precision: Annotated[str, typer.Option(help="fp32 or bf16.")] = "fp32",
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
) -> None:
    """Estimate poses: every target of a BOP split (→ results CSV) or one image (→ JSON)."""
    from ncf.inference.estimate import InferenceConfig
    from ncf.methods.baseline import load_estimator

    if precision not in ("fp32", "bf16"):
        raise _fail(f"--precision: fp32 or bf16, got {precision!r}")
    if device not in ("auto", "cpu", "cuda"):
        raise _fail(f"--device: auto, cpu or cuda, got {device!r}")
    if device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise _fail("--device cuda: CUDA is not available on this machine")
    if early_stop is not None and not 0 < early_stop < 1:
        raise _fail(f"--early-stop: a probability in (0, 1), got {early_stop}")
    config = InferenceConfig(step_mm=step_mm, levels=levels, iterations=iterations,
                             confidence=early_stop, precision=precision)  # fmt: skip
    estimators = {}
    for path in run:
        estimator = load_estimator(path, device=device, config=config)
        if estimator.obj_id in estimators:
            raise _fail(f"--run {path}: a second run for obj_id {estimator.obj_id}")
        estimators[estimator.obj_id] = estimator
    near_far = _pair(depth_range, "depth-range") if depth_range else None
    if image is not None:
        if dataset is not None:
            raise _fail("--image and --dataset: give one of them")
        if K is None or near_far is None or json_out is None:
            raise _fail("--image needs --K, --depth-range and --json")
        if len(estimators) != 1:
            raise _fail("--image: give exactly one --run")
        _estimate_image(next(iter(estimators.values())), run[0], image, _intrinsics(K), near_far,
                        json_out, overlay, model)  # fmt: skip
        return
    if dataset is None or out is None:
        raise _fail("give --dataset and --out (or --image, --K, --depth-range and --json)")
    from ncf.inference.split import estimate_split

    bar = tqdm(desc="estimate", unit="image", disable=not sys.stderr.isatty())

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        summary = estimate_split(estimators, dataset, split, out, targets, near_far,
                                 save_correspondences, progress)  # fmt: skip
    finally:
        bar.close()
    resumed = f" ({summary.skipped_images} done before)" if summary.skipped_images else ""
    typer.echo(f"{summary.estimates} estimates for {summary.images} images{resumed}, "
               f"median {summary.seconds_per_image:.2f} s per image → {out}")  # fmt: skip


def _estimate_image(estimator, run: Path, image: Path, K, near_far, json_out: Path,
                    overlay: Path | None, model: Path | None) -> None:  # fmt: skip
    import json

    from ncf.bop.files import write_text
    from ncf.bop.images import read_rgb, write_rgb

    rgb = read_rgb(image)
    result = estimator.estimate(rgb, K, near_far)
    content = {
        "obj_id": estimator.obj_id, "has_pose": result.has_pose, "reason": result.reason,
        "cam_R_obj": result.cam_R_obj.ravel().tolist(), "cam_t_obj": result.cam_t_obj.tolist(),
        "score": result.score, "num_correspondences": result.num_correspondences,
        "num_inliers": result.num_inliers, "num_queries": result.num_queries,
        "timings": result.timings,
    }  # fmt: skip
    write_text(json_out, json.dumps(content, indent=1))
    if overlay is not None:
        from ncf.bop.ply import read_ply
        from ncf.viz.overlay import pose_overlay

        path = model or _run_model_path(run, estimator.obj_id)
        mesh = read_ply(path)
        write_rgb(overlay, pose_overlay(rgb, mesh, K, (result.cam_R_obj, result.cam_t_obj)
                                        if result.has_pose else None))  # fmt: skip
    status = f"{result.num_inliers} inliers of {result.num_correspondences}" if result.has_pose \
        else result.reason  # fmt: skip
    typer.echo(f"obj {estimator.obj_id}: {status} in {result.timings['total']:.2f} s → {json_out}")


def _run_model_path(run: Path, obj_id: int) -> Path:
    import json

    from ncf.bop.records import model_filename

    dataset = json.loads((run / "config.json").read_text(encoding="utf-8"))["train"]["dataset"]
    path = Path(dataset) / "models" / model_filename(obj_id)
    if not path.is_file():
        raise _fail(f"--overlay: {path} not found; give --model PLY")
    return path


@app.command("visualize")
@reports_bad_input
def visualize_command(
    run: Annotated[Path, typer.Option(help="Run folder of `ncf train`.")],
    out: Annotated[Path, typer.Option(help="Folder for the pictures.")],
    dataset: Annotated[
        Path | None, typer.Option(help="BOP dataset (with --scene-id/--im-id).")
    ] = None,
    split: Annotated[str, typer.Option(help="Split of --dataset.")] = "test",
    scene_id: Annotated[int | None, typer.Option(help="Scene of --dataset.")] = None,
    im_id: Annotated[int | None, typer.Option(help="Image of --dataset.")] = None,
    image: Annotated[
        Path | None, typer.Option(help="An RGB image instead of a dataset view.")
    ] = None,
    K: Annotated[str | None, typer.Option("--K", help="fx,fy,cx,cy of --image, pixels.")] = None,
    depth_range: Annotated[
        str | None, typer.Option(help="NEAR,FAR mm (default: the split's GT range).")
    ] = None,
    model: Annotated[
        Path | None, typer.Option(help="PLY of the object (default: the run's dataset model).")
    ] = None,
) -> None:
    """Pictures of one estimate: pose overlay, coloured correspondences, reconstructed mesh."""
    from ncf.bop.ply import read_ply
    from ncf.methods.baseline import load_estimator
    from ncf.viz.figures import write_figures

    estimator = load_estimator(run)
    gt = None
    if dataset is not None:
        from ncf.bop import BopDataset
        from ncf.inference.split import split_depth_range

        if scene_id is None or im_id is None:
            raise _fail("--dataset needs --scene-id and --im-id")
        data = BopDataset(dataset)
        scene = data.scene(split, scene_id)
        if im_id not in scene.camera:
            raise _fail(f"{scene.path / 'scene_camera.json'}: no image {im_id}")
        rgb, K_matrix = scene.load_rgb(im_id), scene.camera[im_id].K
        gts = [g for g in (scene.gt or {}).get(im_id, []) if g.obj_id == estimator.obj_id]
        gt = (gts[0].cam_R_obj, gts[0].cam_t_obj) if gts else None
        near_far = (
            _pair(depth_range, "depth-range") if depth_range else split_depth_range(data, split)
        )
        mesh_path = model or data.model_path(estimator.obj_id)
    else:
        from ncf.bop.images import read_rgb

        if image is None or K is None or depth_range is None:
            raise _fail("give --dataset/--scene-id/--im-id, or --image with --K and --depth-range")
        rgb, K_matrix = read_rgb(image), _intrinsics(K)
        near_far = _pair(depth_range, "depth-range")
        mesh_path = model or _run_model_path(run, estimator.obj_id)
    figures = write_figures(estimator, rgb, K_matrix, near_far, out, read_ply(mesh_path), gt)
    for name, path in figures.files.items():
        typer.echo(f"{name:16s} {path}")


@app.command("demo")
@reports_bad_input
def demo_command(
    out: Annotated[Path, typer.Option(help="Output folder (data, results, report.html).")] = Path(
        "outputs/demo"
    ),
    train: Annotated[bool, typer.Option(help="Retrain every model from scratch first.")] = False,
    runs: Annotated[
        Path | None, typer.Option(help="Use the runs in this folder instead of the shipped ones.")
    ] = None,
    workers: Annotated[int, typer.Option(min=1, help="Rendering processes.")] = 2,
) -> None:
    """The whole method on the built-in objects: synthesise an occluded test split, estimate
    with NCF and both baselines, evaluate (BOP), analyse occlusion, write report.html."""
    from ncf.app.demo import run_demo

    bars: list = []

    def progress_factory(description: str, total: int):
        bar = tqdm(total=total, desc=description, disable=not sys.stderr.isatty(), leave=False)
        bars.append(bar)

        def update(*done) -> None:
            bar.n = done[0]
            bar.refresh()

        return update

    try:
        run_demo(out, train=train, runs_dir=runs, workers=workers, say=typer.echo,
                 progress_factory=progress_factory)  # fmt: skip
    finally:
        for bar in bars:
            bar.close()


def main() -> None:
    app()
