"""How a rendered split's scenes compare with a real split's, from the annotations alone (never
the pixels): per annotated instance its distance to the camera (mm), its box size (√(w·h) of
bbox_obj, px) and its visible fraction; per image the number of annotated instances. Prints
their quantiles side by side and, with --plot, draws the histograms.

    .venv/bin/python experiments/scene_statistics.py \\
        --split "LM-O real test" ../shared/data/lmo test \\
        --split "our LM-O renders" outputs/lmo_real/data train_synth \\
        [--obj-ids 1,5,6,8,9,10,11,12] [--plot docs/scene_statistics.png]
"""

from __future__ import annotations

import argparse

import numpy as np

from ncf.bop import BopDataset

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)
MEASURES = ("distance mm", "box px", "visible fraction", "instances per image")


def statistics(root: str, split: str, obj_ids: set[int] | None) -> dict[str, np.ndarray]:
    """The measures of :data:`MEASURES` over every annotated instance (of ``obj_ids``) and image
    of the split."""
    dataset = BopDataset(root)
    out: dict[str, list[float]] = {name: [] for name in MEASURES}
    for scene_id in dataset.scene_ids(split):
        scene = dataset.scene(split, scene_id)
        for im_id in scene.im_ids:
            gts, infos = (scene.gt or {}).get(im_id, []), (scene.gt_info or {}).get(im_id, [])
            count = 0
            for gt, info in zip(gts, infos, strict=True):
                if obj_ids is not None and gt.obj_id not in obj_ids:
                    continue
                count += 1
                out["distance mm"].append(float(np.linalg.norm(gt.cam_t_obj)))
                out["visible fraction"].append(info.visib_fract)
                if info.bbox_obj is not None and info.bbox_obj[2] > 0:
                    out["box px"].append(float(np.sqrt(info.bbox_obj[2] * info.bbox_obj[3])))
            out["instances per image"].append(count)
    return {name: np.asarray(values) for name, values in out.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", nargs=3, action="append", required=True,
                        metavar=("NAME", "DATASET", "SPLIT"))  # fmt: skip
    parser.add_argument("--obj-ids", default=None, help="count only these objects' instances")
    parser.add_argument("--plot", default=None, help="PNG of the histograms")
    args = parser.parse_args()
    obj_ids = None if args.obj_ids is None else {int(v) for v in args.obj_ids.split(",")}
    stats = {name: statistics(root, split, obj_ids) for name, root, split in args.split}
    head = " / ".join(f"q{int(q * 100)}" for q in QUANTILES)
    for measure in MEASURES:
        print(f"{measure} ({head}):")
        for name, values in stats.items():
            cells = " / ".join(f"{v:.3g}" for v in np.quantile(values[measure], QUANTILES))
            print(f"  {name:>24}: {cells}   (n = {len(values[measure])})")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axes = plt.subplots(1, len(MEASURES), figsize=(4 * len(MEASURES), 3.2))
        for axis, measure in zip(axes, MEASURES, strict=True):
            low = min(v[measure].min() for v in stats.values())
            high = max(v[measure].max() for v in stats.values())
            bins = np.linspace(low, high, 30)
            for name, values in stats.items():
                axis.hist(values[measure], bins=bins, density=True, alpha=0.5, label=name)
            axis.set_title(measure)
        axes[0].legend(fontsize=8)
        figure.tight_layout()
        figure.savefig(args.plot, dpi=80)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
