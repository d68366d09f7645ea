"""Ship an LM-O run as ``ncf/weights/lmo/METHOD``: its config, its weights in float16 (half the
bytes, each weight rounded to 11 significant bits), its learning curve and a model card; not its
training state, and not the meshes it was trained on: those are BOP's LM models, which every
user of these runs has with the dataset (``ncf estimate --dataset`` takes them from the
dataset's ``models`` folder, checked by their vertices, or from ``--models``).

    .venv/bin/python experiments/ship_lmo.py outputs/lmo_real/ship_ncf ncf \\
        --results outputs/lmo_real/gap/report.md [--note "interim: ..."]

The card gives the run's data (the split and, for a rendered one, its ``ncf synth`` settings),
its budget (steps, batch, views in all and per object, hours trained), its last validation and
the results fragment given (e.g. ``experiments/lmo_gap.sh``'s report).
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path

from gap_report import LMO_NAMES  # experiments/ is on the path of a script run from it

from ncf.runs import Run, store_weights_in_float16

SHIPPED = Path(__file__).resolve().parents[1] / "ncf" / "weights" / "lmo"
METHODS = ("ncf", "bl-full", "bl-visib", "detector")
KEPT = ("config.json", "weights.safetensors", "log.csv", "val.csv")


def last_row(path: Path) -> dict[str, str]:
    """The last row of a run's CSV log (empty when there is none)."""
    if not path.is_file():
        return {}
    rows = list(csv.DictReader(path.open()))
    return rows[-1] if rows else {}


def card(run: Run, method: str, results: str, note: str) -> str:
    """The model card's markdown."""
    train = run.train
    steps = run.trained_steps() or 0
    views = steps * int(train["batch_size"])
    objects = ", ".join(f"{i} {LMO_NAMES.get(i, '')}".strip() for i in run.obj_ids)
    data = Path(train["dataset"])
    recipe = data / "synth_config.json"
    settings = ""
    if recipe.is_file():
        split = json.loads(recipe.read_text()).get(train["split"], {})
        kind = "tabletop" if split.get("composition") == "tabletop" else "config"
        keys = ("composition", "num_images", "seed", "backgrounds", kind)
        scene = {k: split[k] for k in keys if k in split}
        flat = {**{k: v for k, v in scene.items() if k != kind}, **scene.get(kind, {})}
        block = "\n".join(f"  - {key}: `{json.dumps(value)}`" for key, value in flat.items())
        settings = f"; its `ncf synth` settings:\n{block}"
    log, val = last_row(run.path / "log.csv"), last_row(run.path / "val.csv")
    hours = float(log.get("seconds", 0.0)) / 3600
    lines = [
        f"# LM-O {method}: {train['preset']}, {len(run.obj_ids)} objects",
        "",
        *([note, ""] if note else []),
        f"- Method: `{method}`; network preset `{train['preset']}` (`ncf info --preset "
        f"{train['preset']}`); objects: {objects}.",
        f"- Data: `{train['split']}` of `{train['dataset']}` (renders of the LM-O models; the 40 "
        f"real LM-O images are never training data){settings}",
        f"- Budget: {steps:,} steps of batch {train['batch_size']} = {views:,} "
        + ("images" if method == "detector"
           else f"views ({views // len(run.obj_ids):,} per object)")
        + f", {hours:.1f} h of training on CPU cores; "
        f"{train['optimizer']} at {train['lr']}, {train['schedule']} schedule, augmentation "
        f"{train.get('augmentation', 'mild')}.",
        f"- Last validation ({train.get('val_split')}): "
        + ", ".join(f"{k} {v}" for k, v in val.items() if k not in ("seconds",)),
        "- Weights stored in float16; the meshes are not shipped: `ncf estimate --dataset LMO` "
        "takes them from LMO/models (the same vertices are checked), `--models FOLDER` "
        "otherwise.",
        "",
        "## Results",
        "",
        "\n".join("#" + line if line.startswith("## ") else line
                  for line in results.strip().splitlines()) if results else "(none given)",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("method", choices=METHODS)
    parser.add_argument("--results", type=Path, help="markdown fragment for the card")
    parser.add_argument("--note", default="", help="a line at the card's top")
    parser.add_argument("--score-threshold", type=float,
                        help="detector: the score threshold chosen on renders (best F1 of "
                             "ncf evaluate --detections), kept in its config")  # fmt: skip
    args = parser.parse_args()
    run = Run.read(args.run)
    if (run.method == "detector") != (args.method == "detector") or (
        args.method != "detector" and run.method != args.method
    ):
        raise SystemExit(f"error: {args.run} is a {run.method} run, not {args.method}")
    dest = SHIPPED / args.method
    partial = dest.with_name(dest.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    for name in KEPT:
        if (args.run / name).is_file():
            shutil.copy2(args.run / name, partial / name)
    store_weights_in_float16(partial)
    if args.score_threshold is not None:
        if args.method != "detector":
            raise SystemExit("error: --score-threshold is a detector's")
        config = json.loads((partial / "config.json").read_text())
        config["model"]["detector"]["score_threshold"] = args.score_threshold
        (partial / "config.json").write_text(json.dumps(config, indent=1, sort_keys=True) + "\n")
    results = args.results.read_text() if args.results else ""
    (partial / "MODEL_CARD.md").write_text(card(run, args.method, results, args.note))
    shutil.rmtree(dest, ignore_errors=True)
    partial.rename(dest)
    print(f"shipped {args.run} as {dest}")


if __name__ == "__main__":
    main()
