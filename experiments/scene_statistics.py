"""How a rendered split's scenes compare with a real split's, from the annotations alone (never
the pixels): per annotated instance its distance to the camera (mm), its box size (√(w·h) of
bbox_obj, px) and its visible fraction; per image the number of annotated instances and the
camera's elevation, roll and the objects' spread over the table (ncf/synth/statistics.py).
Prints their quantiles side by side, the tabletop options that cover the first split and, with
--plot, draws the histograms.

    .venv/bin/python experiments/scene_statistics.py \\
        --split "LM-O real test" ../shared/data/lmo test \\
        --split "our LM-O renders" outputs/lmo_real/data train_synth \\
        [--obj-ids 1,5,6,8,9,10,11,12] [--plot docs/scene_statistics.png]
"""

from __future__ import annotations

import argparse

import numpy as np

from ncf.synth.statistics import scene_statistics, tabletop_options

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)
#: Printed measure → SceneStatistics field.
MEASURES = {
    "distance mm": "distance_mm", "box px": "box_px", "visible fraction": "visible_fraction",
    "instances per image": "instances", "camera elevation deg": "elevation_deg",
    "camera roll deg": "roll_deg", "spread over the table mm": "spread_mm",
}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", nargs=3, action="append", required=True,
                        metavar=("NAME", "DATASET", "SPLIT"))  # fmt: skip
    parser.add_argument("--obj-ids", default=None, help="count only these objects' instances")
    parser.add_argument("--plot", default=None, help="PNG of the histograms")
    args = parser.parse_args()
    obj_ids = None if args.obj_ids is None else {int(v) for v in args.obj_ids.split(",")}
    by_split = {name: scene_statistics(root, split, obj_ids) for name, root, split in args.split}
    stats = {name: {m: getattr(s, f) for m, f in MEASURES.items()} for name, s in by_split.items()}
    head = " / ".join(f"q{int(q * 100)}" for q in QUANTILES)
    for measure in MEASURES:
        print(f"{measure} ({head}):")
        for name, values in stats.items():
            measured = values[measure]
            cells = (
                " / ".join(f"{v:.3g}" for v in np.quantile(measured, QUANTILES))
                if len(measured)
                else "— (no table: fewer than half the objects stand upright)"
            )
            print(f"  {name:>24}: {cells}   (n = {len(values[measure])})")
    first = by_split[args.split[0][0]]
    print(f"{args.split[0][0]}: upright share {first.upright_share:.2f}; tabletop options that "
          f"cover it: {' '.join(tabletop_options(first))}")  # fmt: skip
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axes = plt.subplots(1, len(MEASURES), figsize=(3.4 * len(MEASURES), 3.0))
        for axis, measure in zip(axes, MEASURES, strict=True):
            shown = {name: v[measure] for name, v in stats.items() if len(v[measure])}
            low = min(v.min() for v in shown.values())
            high = max(v.max() for v in shown.values())
            bins = np.linspace(low, high, 30)
            for name, values in shown.items():
                axis.hist(values, bins=bins, density=True, alpha=0.5, label=name)
            axis.set_title(measure)
        axes[0].legend(fontsize=8)
        figure.tight_layout()
        figure.savefig(args.plot, dpi=80)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
