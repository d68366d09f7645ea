"""Trains the demo's models with their recipes (``DemoRecipe`` in ``ncf/app/demo_training.py``
names the recipe of each run, ``ncf/training/recipes.py`` holds them: one zoom-mode run per pose
method and built-in object — ``pebble_ncf``, ``pebble_bl-full``, ``pebble_bl-visib``,
``box_ncf``, ... with the same budget — and the detector of the four objects) into
outputs/final/, and copies the finished ones into ncf/weights/, whose weights it stores in float16
(half the bytes; each weight rounded to 11 significant bits) and whose runs share one models
folder, ncf/weights/objects/ (each built-in model once, not once per run): the 13 runs fit 20 MB.
Resumable: rerun to go on.

    experiments/demo_data.sh                                  # the training data (once)
    OMP_NUM_THREADS=1 .venv/bin/python experiments/train_demo_weights.py pebble_ncf detector &
    OMP_NUM_THREADS=1 .venv/bin/python experiments/train_demo_weights.py pebble_bl-full
    .venv/bin/python experiments/train_demo_weights.py --copy     # only copy finished runs
    .venv/bin/python experiments/train_demo_weights.py --copy --partial box_bl-visib  # a checkpoint
    .venv/bin/python experiments/train_demo_weights.py --list     # the recipe's run names

One core per process (or OMP_NUM_THREADS=2 for one run on two cores); the README says how long
each run took on which CPU.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from ncf.app.demo_training import train_models, training_configs
from ncf.runs import Run, is_run_folder, store_weights_in_float16

DATA = Path("outputs/demo_training/data")
RUNS = Path("outputs/final")
WEIGHTS = Path("ncf/weights")
SHARED_MODELS = WEIGHTS / "objects"
BUDGET_BYTES = 20_000_000
SHIPPED = ("config.json", "weights.safetensors", "val.csv", "log.csv")


def copy(name: str, partial: bool = False) -> None:
    """RUN → ncf/weights/RUN: what inference needs and the learning curves (not the state).
    A run short of its steps is copied only if ``partial`` (its last checkpoint, which the demo's
    report and ``Run.trained_steps`` show as such)."""
    source, target = RUNS / name, WEIGHTS / name
    if not (source / "weights.safetensors").is_file():
        return
    run = Run.read(source)
    trained = run.trained_steps()
    steps = f"{trained} of {run.train['steps']} steps"
    if (trained or 0) < run.train["steps"]:
        if not partial:
            print(f"{source}: {steps}, not copied (--partial copies it)")
            return
        print(f"{source}: {steps}, copied as it is (--partial)")
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(source / "objects", target / "objects")
    for file in SHIPPED:
        if (source / file).is_file():
            shutil.copy(source / file, target / file)
    print(f"copied {source} → {target}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    recipe = list(training_configs(DATA, RUNS))
    parser.add_argument("names", nargs="*", default=recipe, help="runs of the recipe (all)")
    parser.add_argument("--copy", action="store_true", help="only copy the finished runs")
    parser.add_argument("--partial", action="store_true",
                        help="with --copy: also copy runs short of their steps (their checkpoint)")
    parser.add_argument("--list", action="store_true", help="print the recipe's run names")
    args = parser.parse_args()
    if args.list:
        print("\n".join(recipe))
        return
    unknown = sorted(set(args.names) - set(recipe))
    if unknown:
        parser.error(f"not runs of the recipe: {', '.join(unknown)} (--list shows them)")
    if args.partial and not args.copy:
        parser.error("--partial goes with --copy")
    if not args.copy:
        def show(name: str, step: int, total: int) -> None:
            print(f"\r{name}: {step}/{total}", end="", flush=True)

        train_models(DATA, RUNS, names=tuple(args.names), progress=show)
        print()
    for name in args.names:
        copy(name, partial=args.partial)
    for run in sorted(WEIGHTS.iterdir()):
        if not is_run_folder(run):
            continue
        Run.read(run).share_models(SHARED_MODELS)
        if saved := store_weights_in_float16(run):
            print(f"{run}: weights stored in float16 ({saved / 1e6:.1f} MB less)")
    total = sum(f.stat().st_size for f in WEIGHTS.rglob("*") if f.is_file())
    print(f"{WEIGHTS}: {total / 1e6:.1f} MB of {BUDGET_BYTES / 1e6:.0f} MB")
    if total > BUDGET_BYTES:
        raise SystemExit(f"error: {WEIGHTS} holds {total / 1e6:.1f} MB, over the budget")


if __name__ == "__main__":
    main()
