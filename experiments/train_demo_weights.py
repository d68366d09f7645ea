"""Trains the demo's models with the recipe (``DemoRecipe`` in ``ncf/app/demo.py``: one zoom-mode
run per method for the pebble — NCF, BL-full, BL-visib, the same budget — and the detector of
the four built-in objects) into outputs/final/, and copies them into ncf/weights/. Resumable:
rerun to go on.

    experiments/demo_data.sh                       # the training data (once)
    OMP_NUM_THREADS=1 .venv/bin/python experiments/train_demo_weights.py ncf detector &
    OMP_NUM_THREADS=1 .venv/bin/python experiments/train_demo_weights.py bl-full bl-visib
    .venv/bin/python experiments/train_demo_weights.py --copy   # only copy finished runs

One core per process; the README says how long each run took.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from ncf.app.demo import METHODS, train_models

DATA = Path("outputs/demo_training/data")
RUNS = Path("outputs/final")
WEIGHTS = Path("ncf/weights")
SHIPPED = ("config.json", "weights.safetensors", "val.csv", "log.csv")


def copy(name: str) -> None:
    """RUN → ncf/weights/RUN: what inference needs and the learning curves (not the state)."""
    source, target = RUNS / name, WEIGHTS / name
    if not (source / "weights.safetensors").is_file():
        return
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(source / "objects", target / "objects")
    for file in SHIPPED:
        if (source / file).is_file():
            shutil.copy(source / file, target / file)
    print(f"copied {source} → {target}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=[*METHODS, "detector"])
    parser.add_argument("--copy", action="store_true", help="only copy the finished runs")
    args = parser.parse_args()
    if not args.copy:
        def show(name: str, step: int, total: int) -> None:
            print(f"\r{name}: {step}/{total}", end="", flush=True)

        train_models(DATA, RUNS, names=tuple(args.names), progress=show)
        print()
    for name in args.names:
        copy(name)


if __name__ == "__main__":
    main()
