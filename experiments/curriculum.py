"""The curriculum lever: the recipe's NCF run of one object (``DemoRecipe``, as
``train_demo_weights.py`` trains it) in two stages at the recipe's budget. The first
``--easy-steps`` train on clean renders of the object alone — no distractors, no occluders, no
partial views, no ground plane, the demo's viewing directions, depths and photometry otherwise
(the positive control's setting with every orientation) — and the rest of the recipe's steps on
its training split (train_big), started from the first stage's weights (``ncf train
--init-from``: a fresh Adam, its own warm-up and cosine decay). Is a network that first learns
the object's geometry and orientation where nothing hides it faster to learn the cluttered,
occluded views?

    experiments/demo_data.sh                                         # the training data (once)
    OMP_NUM_THREADS=2 .venv/bin/python experiments/curriculum.py box_ncf
    NAME=box_ncf_curriculum experiments/run_draws.sh outputs/levers/box_ncf_curriculum/full 2

→ outputs/levers/RUN_curriculum (or ``--out``): ``easy/`` and ``full/``, two run folders, and
``curve.csv``, both stages' validation (val_zoom, the recipe's: coordinate and SDF errors and
pose recall on 48 held-out instances) against the steps, views and seconds of the two stages
together, beside the shipped run's ``ncf/weights/RUN/val.csv``. The clean renders are a split
of the demo data (``train_clean_<obj_id>``, seed 31, no other split's seed). Resumable: rerun
the same command.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ncf.app.demo_training import DemoRecipe, recipe_ncf_run
from ncf.config import TrainConfig
from ncf.errors import DataError
from ncf.runs import append_csv, read_csv
from ncf.synth.job import SynthJob
from ncf.synth.writer import synthesize
from ncf.training.loop import train

DATA = Path("outputs/demo_training/data")
RUNS = Path("outputs/levers")
CLEAN_SEED = 31
CLEAN = dict(targets_per_image=(1, 1), distractors_per_image=(0, 0), occluded_share=0.0,
             partial_view_share=0.0, ground_plane_share=0.0)  # fmt: skip
"""One target per image, nothing else in the scene but the background photo."""


def render_clean(obj_id: int, images: int, workers: int) -> str:
    """Renders (or resumes) the clean split of ``obj_id`` with the demo data's cameras and
    viewing directions (``DemoRecipe.synth_config``); returns its name."""
    split = f"train_clean_{obj_id}"
    config = dataclasses.replace(DemoRecipe().synth_config(), **CLEAN)
    job = SynthJob(out=DATA, split=split, num_images=images, config=config,
                   obj_ids=(obj_id,), seed=CLEAN_SEED)  # fmt: skip
    synthesize(job, None, workers=workers,
               progress=lambda done: print(f"\r{split}: {done}/{images}", end="", flush=True))
    print()
    return split


def stages(recipe: TrainConfig, clean_split: str, easy_steps: int, out: Path
           ) -> tuple[TrainConfig, TrainConfig]:  # fmt: skip
    """The two runs: ``easy_steps`` of the recipe on ``clean_split`` into OUT/easy, then the
    rest of its steps on its own split from those weights into OUT/full, each stage with the
    recipe's warm-up and a cosine decay over its own steps."""
    easy = dataclasses.replace(recipe, split=clean_split, steps=easy_steps, out=str(out / "easy"))
    full = dataclasses.replace(recipe, steps=recipe.steps - easy_steps, init_from=easy.out,
                               out=str(out / "full"))  # fmt: skip
    return easy, full


def joined_curve(easy: Path, full: Path, out: Path) -> None:
    """``out``: both stages' val.csv rows, the second stage's steps, views and seconds counted
    on from the first stage's end, and a ``stage`` column (1: easy, 2: full)."""
    first = read_csv(easy / "val.csv")
    end = first[-1] if first else {"step": 0, "views": 0, "seconds": 0.0}
    out.unlink(missing_ok=True)
    for stage, rows, offset in ((1, first, None), (2, read_csv(full / "val.csv"), end)):
        for row in rows:
            if offset is not None:
                row |= {key: row[key] + offset[key] for key in ("step", "views", "seconds")}
            append_csv(out, {"stage": stage, **row})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="an NCF run of the recipe, e.g. box_ncf")
    parser.add_argument("--easy-steps", type=int, default=5000,
                        help="steps on the clean renders (of the recipe's 20,000)")
    parser.add_argument("--easy-images", type=int, default=2000, help="clean renders")
    parser.add_argument("--workers", type=int, default=2, help="rendering processes")
    parser.add_argument("--out", type=Path, default=None,
                        help="default: outputs/levers/RUN_curriculum")
    args = parser.parse_args()
    try:
        recipe = recipe_ncf_run(DATA, RUNS, args.run)
    except ValueError as error:
        parser.error(str(error))
    if not 0 < args.easy_steps < recipe.steps:
        parser.error(f"--easy-steps must lie between 0 and the recipe's {recipe.steps}")
    out = args.out or RUNS / f"{args.run}_curriculum"
    (obj_id,) = recipe.obj_ids
    clean = render_clean(obj_id, args.easy_images, args.workers)
    easy, full = stages(recipe, clean, args.easy_steps, out)
    try:
        for stage in (easy, full):
            def show(log, stage=stage) -> None:
                print(f"\r{stage.out}: {log.step}/{stage.steps}", end="", flush=True)

            train(stage, resume=True, progress=show)
            print()
    except DataError as error:
        parser.exit(2, f"error: {error}\n")
    joined_curve(Path(easy.out), Path(full.out), out / "curve.csv")
    print(f"{out / 'curve.csv'}: beside ncf/weights/{args.run}/val.csv")


if __name__ == "__main__":
    main()
