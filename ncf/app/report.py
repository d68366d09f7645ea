"""``report.html`` of the demo: the method table in the layout of the paper's Table 1, the
per-object table, the occlusion plots and a gallery of estimates (input, pose overlay, coloured
correspondences, reconstructed mesh from two views). Images are written alongside the HTML."""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset
from ncf.bop.files import write_text
from ncf.bop.images import write_rgb
from ncf.bop.records import TARGET_MIN_VISIB_FRACT
from ncf.eval import analysis
from ncf.eval.evaluate import Evaluation
from ncf.inference.detections import DetectionSource
from ncf.inference.estimate import PoseEstimator
from ncf.viz.overlay import pose_overlay

SCORE_COLUMNS = (
    ("AR", "bop19_average_recall"),
    ("AR_VSD", "bop19_average_recall_vsd"),
    ("AR_MSSD", "bop19_average_recall_mssd"),
    ("AR_MSPD", "bop19_average_recall_mspd"),
    ("Time (s)", "bop19_average_time_per_image"),
)
GALLERY_VISIBILITY = (1.0, 0.75, 0.5, 0.3)
GT_BOXES = ", GT boxes"
"""What the name of a report's row ends with when its method looks through the GT boxes (an
oracle): "NCF, GT boxes"."""
RATIO_OF = ("NCF", "BL-full")
"""The per-object table's ratio column: NCF's AR over BL-full's (the paper's comparison)."""

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8em 0; }
th, td { padding: 0.3em 0.9em; border-bottom: 1px solid #e4e4e4; text-align: right; }
th:first-child, td:first-child { text-align: left; }
tr.best td { font-weight: 600; }
.gallery { display: grid; grid-template-columns: repeat(5, 1fr); gap: 6px; align-items: start; }
.gallery img { width: 100%; border: 1px solid #ccc; }
.gallery .caption { grid-column: 1 / -1; margin-top: 1em; font-weight: 600; }
.small { color: #666; font-size: 0.9em; }
figure { margin: 0; } figcaption { font-size: 0.8em; color: #555; text-align: center; }
"""


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "–"
    return f"{value:.3f}" if isinstance(value, float) else html.escape(str(value))


def method_table(evaluations: dict) -> str:
    """HTML table: one row per method, the paper's Table 1 columns."""
    head = "".join(f"<th>{name}</th>" for name, _ in SCORE_COLUMNS)
    rows = []
    best = max(evaluations, key=lambda m: evaluations[m].scores.get(SCORE_COLUMNS[0][1], -1))
    for method, ev in evaluations.items():
        cells = "".join(f"<td>{_fmt(ev.scores.get(key))}</td>" for _, key in SCORE_COLUMNS)
        css = ' class="best"' if method == best else ""
        rows.append(f"<tr{css}><td>{html.escape(method)}</td>{cells}</tr>")
    return f"<table><tr><th>Method</th>{head}</tr>{''.join(rows)}</table>"


def ratio(numerator: float | None, denominator: float | None) -> str:
    """Two ARs' ratio as text, "1.46×" for 0.625 / 0.428; "–" where either is missing, or the
    denominator 0 or not finite."""
    if numerator is None or not denominator or not np.isfinite([numerator, denominator]).all():
        return "–"
    return f"{numerator / denominator:.2f}×"


def object_table(evaluations: dict, names: dict[int, str], per_object: dict | None = None
                 ) -> str:  # fmt: skip
    """HTML table: one row per object, a column per method, and a last row of the methods' ARs
    (from ``evaluations``); the object rows come from ``per_object`` (method → evaluation,
    default ``evaluations``), which may cover more objects ("–": no model). With NCF and BL-full
    both in the table, a last column gives their ratio (the paper's comparison)."""
    rows = analysis.ar_table(per_object or evaluations)
    rows[-1] = analysis.ar_table(evaluations)[-1]
    methods = list(evaluations)
    compared = [m for m in RATIO_OF if m in methods]
    head = "".join(f"<th>{html.escape(m)}</th>" for m in methods)
    if len(compared) == 2:
        head += f"<th>{html.escape(' ÷ '.join(compared))}</th>"
    body = []
    for row in rows:
        label = row["obj_id"]
        if label.isdigit():
            label = f"{label} ({names.get(int(label), '?')})"
        cells = "".join(f"<td>{_fmt(row[m])}</td>" for m in methods)
        if len(compared) == 2:
            cells += f"<td>{ratio(row[compared[0]], row[compared[1]])}</td>"
        body.append(f"<tr><td>{html.escape(label)}</td>{cells}</tr>")
    return f"<table><tr><th>Object</th>{head}</tr>{''.join(body)}</table>"


def visibility_table(evaluations: dict) -> str:
    """HTML table: AR per visible-fraction bin (rows) for each method (columns)."""
    methods = list(evaluations)
    bins = [r["visibility"] for r in next(iter(evaluations.values())).per_visibility]
    head = "".join(f"<th>{html.escape(m)}</th>" for m in methods)
    body = []
    for i, label in enumerate(bins):
        first = next(iter(evaluations.values())).per_visibility[i]
        cells = "".join(f"<td>{_fmt(evaluations[m].per_visibility[i]['ar'])}</td>"
                        for m in methods)  # fmt: skip
        body.append(f"<tr><td>{label} ({first['instances']})</td>{cells}</tr>")
    return f"<table><tr><th>Visible (instances)</th>{head}</tr>{''.join(body)}</table>"


def occlusion_plot(path: Path, mssd: dict, inliers: dict) -> None:
    """Two panels against the visible fraction: correspondence inlier fraction and the mean
    MSSD error relative to the diameter, one line per method (the paper's Fig. 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    centres = (analysis.VISIBILITY_EDGES[:-1] + analysis.VISIBILITY_EDGES[1:]) / 2
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for method, stats in inliers.items():
        values = [np.nan if v is None else v for v in stats.all]
        axes[0].plot(centres, values, "o-", lw=2, label=method)
    axes[0].set(xlabel="visible fraction of the object", ylabel="inlier fraction",
                title="Correspondence inliers (NCF: < 20 mm, baselines: < 4 px)",
                xlim=(0, 1), ylim=(0, 1))  # fmt: skip
    for method, values in mssd.items():
        axes[1].plot(centres, [np.nan if v is None else v for v in values], "o-", lw=2,
                     label=method)  # fmt: skip
    axes[1].set(xlabel="visible fraction of the object", ylabel="MSSD / diameter (capped at 1)",
                title="Pose error under occlusion (lower is better)", xlim=(0, 1),
                ylim=(0, 1.05))  # fmt: skip
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def pick_gallery(
    data: Path, obj_ids: set[int], count: int = 4, split: str = "test"
) -> list[tuple[int, int, int, float]]:
    """(scene_id, im_id, gt_id, visib_fract) of test instances whose visible fractions are
    nearest to GALLERY_VISIBILITY, one per image."""
    dataset = BopDataset(data)
    candidates = []
    for scene_id in dataset.scene_ids(split):
        scene = dataset.scene(split, scene_id)
        for im_id, gts in (scene.gt or {}).items():
            for gt_id, gt in enumerate(gts):
                fract = scene.gt_info[im_id][gt_id].visib_fract
                if gt.obj_id in obj_ids and fract >= TARGET_MIN_VISIB_FRACT:
                    candidates.append((scene_id, im_id, gt_id, fract))
    chosen, used = [], set()
    for target in GALLERY_VISIBILITY[:count]:
        ranked = sorted(candidates, key=lambda c: abs(c[3] - target))
        for c in ranked:
            if (c[0], c[1]) not in used:
                chosen.append(c)
                used.add((c[0], c[1]))
                break
    return chosen


@dataclass
class DemoMethod:
    """One row of the report: the method's estimators (obj_id → estimator), its evaluation and
    how its models were trained (:func:`ncf.app.demo.recipe_of`)."""

    estimators: dict[int, PoseEstimator]
    evaluation: Evaluation
    trained: dict
    detections: DetectionSource | None = None
    """Where its zoom-mode runs get their boxes (None for full-image runs)."""
    own_objects: Evaluation | None = None
    """Its evaluation on the targets of every object it has a model for, where those are more
    than the scored objects (None: ``evaluation`` covers them all)."""

    @property
    def per_object(self) -> Evaluation:
        """The evaluation whose per-object rows the report shows."""
        return self.own_objects or self.evaluation

    def boxes(self, scene_id: int, im_id: int, rgb, K, obj_id: int) -> list:
        if self.detections is None:
            return []
        found = self.detections.detect(scene_id, im_id, rgb, K)[0]
        return [d for d in found if d.obj_id == obj_id]


def gallery(out: Path, data: Path, methods: dict[str, DemoMethod],
            depth_range: tuple[float, float], split: str = "test") -> str:  # fmt: skip
    """Writes the gallery images under out/gallery and returns its HTML: for each picked
    instance, the pictures of the first method (the field's surface where it has one) and the
    pose overlays of the others."""
    from ncf.viz.figures import write_figures

    dataset = BopDataset(data)
    names = list(methods)
    first, others = methods[names[0]], names[1:]
    parts = []
    for scene_id, im_id, gt_id, fract in pick_gallery(data, set(first.estimators), split=split):
        scene = dataset.scene(split, scene_id)
        gt = scene.gt[im_id][gt_id]
        rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
        pose_gt = (gt.cam_R_obj, gt.cam_t_obj)
        folder = out / "gallery" / f"{scene_id:06d}_{im_id:06d}_{gt.obj_id:02d}"
        mesh = dataset.load_model(gt.obj_id)
        boxes = first.boxes(scene_id, im_id, rgb, K, gt.obj_id)
        figures = write_figures(first.estimators[gt.obj_id], rgb, K, gt.obj_id, folder, mesh,
                                pose_gt, depth_range, boxes)  # fmt: skip
        tiles = [("input", "input"), ("overlay", f"{names[0]} pose (red) vs GT (green)"),
                 ("correspondences", f"{names[0]} correspondences, coloured by y"),
                 ("mesh_camera", "predicted surface, camera view"),
                 ("mesh_novel", "predicted surface, turned 60°")]  # fmt: skip
        for name in others:
            estimator = methods[name].estimators.get(gt.obj_id)
            if estimator is None:
                continue
            theirs = methods[name].boxes(scene_id, im_id, rgb, K, gt.obj_id)
            result = estimator.estimate(rgb, K, gt.obj_id, depth_range=depth_range,
                                        boxes=theirs)[0]  # fmt: skip
            pose = (result.cam_R_obj, result.cam_t_obj) if result.has_pose else None
            key = f"overlay_{slug(name)}"
            path = folder / f"{key}.png"
            write_rgb(path, pose_overlay(rgb, mesh, K, pose, pose_gt))
            figures.files[key] = path
            tiles.append((key, f"{name} pose vs GT"))
        caption = (f"scene {scene_id}, image {im_id}: object {gt.obj_id}, "
                   f"{fract:.0%} visible")  # fmt: skip
        parts.append(f'<div class="caption">{html.escape(caption)}</div>')
        for key, label in tiles:
            if key in figures.files:
                rel = figures.files[key].relative_to(out).as_posix()
                parts.append(f'<figure><img src="{rel}" alt="{html.escape(label)}">'
                             f"<figcaption>{html.escape(label)}</figcaption></figure>")  # fmt: skip
            else:
                parts.append(
                    f"<figure><figcaption>{html.escape(label)}: none</figcaption></figure>"
                )
    return f'<div class="gallery">{"".join(parts)}</div>'


def slug(name: str) -> str:
    """A method's display name as a file name: ``NCF, GT boxes`` → ``ncf-gt-boxes``."""
    return "-".join("".join(c if c.isalnum() else " " for c in name.lower()).split())


def write_report(out: Path, data: Path, methods: dict[str, DemoMethod], mssd: dict,
                 inliers: dict, recipe, split: str = "test",
                 scored_objects: list[int] | None = None) -> Path:  # fmt: skip
    """Writes out/report.html (+ occlusion.png and the gallery) and returns its path;
    ``scored_objects``: the objects whose targets were evaluated (None: all of them)."""
    from ncf.synth.objects import builtin_objects

    names = {k: v.name for k, v in builtin_objects().items()}
    evaluations = {name: m.evaluation for name, m in methods.items()}
    occlusion_plot(out / "occlusion.png", mssd, inliers)
    trained = next(iter(methods.values())).trained
    roll = f", camera roll ±{trained['roll_deg']:g}°" if trained["roll_deg"] else ""
    settings = (f"{recipe.test_images} test images {recipe.width}×{recipe.height}, built-in "
                f"objects at {recipe.depth_range[0]:.0f}–{recipe.depth_range[1]:.0f} mm, 60 % of "
                f"the targets occluded; models: {trained['preset']} preset, batch "
                f"{trained['batch_size']} ({trained['optimizer']}, lr {trained['lr']:g}{roll}) "
                f"on {recipe.train_images} synthetic images")  # fmt: skip

    def head(trained: dict) -> str:
        weight, band = trained["near_weight"], trained["ray_band"]  # recipe_of's: "" for none
        return (f", near-surface head λ_n {weight}" if weight else "") + (
            f", ray band {band}" if band else "")  # fmt: skip

    have = "; ".join(f"{name}: objects {', '.join(map(str, sorted(m.estimators)))}, "
                     f"{m.trained['steps']} steps{head(m.trained)}"
                     for name, m in methods.items())  # fmt: skip
    scored = ("all targets" if scored_objects is None else
              f"the targets of objects {', '.join(map(str, scored_objects))} (those every "
              f"method has a model for)")  # fmt: skip
    body = f"""
<h1>NCF demo: 6DoF pose from one RGB image, built-in objects</h1>
<p class="small">Models used: {html.escape(have)}. Scored: {html.escape(scored)}.
Zoom-mode runs look through the shipped detector; the rows "…{html.escape(GT_BOXES)}" look
through the GT boxes instead (an oracle: what a perfect detector would give, and the methods
compared at equal detection).</p>
<p class="small">{html.escape(settings)}. BOP'19 metrics computed by <code>ncf evaluate</code>
(the official toolkit's numbers); time = wall time per image for all its objects on this
machine.</p>
<h2>Methods (the layout of the paper's Table 1)</h2>
{method_table(evaluations)}
<h2>Per object (AR)</h2>
<p class="small">Every object a method has a model for ("–": no model); the last row is the
AR of the table above (the scored objects).</p>
{object_table(evaluations, names, {n: m.per_object for n, m in methods.items()})}
<h2>Per visible fraction (AR)</h2>
{visibility_table(evaluations)}
<h2>Occlusion</h2>
<img src="occlusion.png" alt="inlier fraction and MSSD recall against the visible fraction"
 style="max-width:100%">
<h2>Gallery</h2>
{gallery(out, data, methods, recipe.depth_range, split)}
"""
    page = (f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>NCF demo'
            f"</title><style>{_STYLE}</style></head><body>{body}</body></html>\n")  # fmt: skip
    path = out / "report.html"
    write_text(path, page)
    return path
