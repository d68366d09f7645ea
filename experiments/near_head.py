"""One lever on the recipe: a demo NCF run (its recipe, ``demo-ncf`` or ``demo-ncf-thin``, on the
demo data, as ``train_demo_weights.py`` trains it) with `ncf train` options that change it, into
outputs/levers/RUN_near (or ``--out``: another setting's run beside it). Any option of
``ncf train`` changes the recipe: ``--near-weight`` (λ_n of the near-surface head; the recipe's is
0.1, 0 is the paper's field without the head), ``--near-delta`` (the head's own δ, mm),
``--zoom-samples-along-rays N`` (the ruler's query points on another object), ``--preset``
(another network, a capacity lever), ``--lr``, ``--optimizer adamw``, ``--warmup-steps N``,
``--zoom-samples-per-view N``, ``--seed``, ``--steps``, ``--precision``, ``--init-from RUN``
(another run's weights: a transfer lever). This script's own ``--batch N``: N training examples
per step instead of the recipe's 16, with the schedule unchanged in views (its steps, warm-up
and validation, checkpoint and log intervals scaled by 16 / N). The learning curve (val.csv:
coordinate and SDF errors and pose recall on 48 held-out instances, against steps, views and
seconds) sits beside the shipped run's, ncf/weights/RUN/val.csv; ``run_draws.sh`` scores it on
the four test draws and ``experiments/near_surface.py`` places its correspondences against the
GT. The head was measured with it before it joined the recipe: ``--near-weight 0.1`` on each
object, against the shipped runs of then, which had none (docs/training.md §4).

    experiments/demo_data.sh                                         # the training data (once)
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --near-weight 1
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --near-delta 2.5 \
        --out outputs/levers/box_ncf_near-delta2.5                # the head's own δ, mm
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --batch 32 \
        --out outputs/levers/box_ncf_near-batch32   # 10,000 steps: the same views

Resumable: rerun the same command (with a larger --steps to go on past the recipe's budget).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from ncf.app.cli import app
from ncf.app.demo_training import DemoRecipe, recipe_ncf_run
from ncf.config import TrainConfig

DATA = Path("outputs/demo_training/data")
RUNS = Path("outputs/levers")


def main() -> None:
    app(["train", *lever_arguments(sys.argv[1:])])


def lever_arguments(argv: list[str]) -> list[str]:
    """The ``ncf train`` arguments of the lever ``argv``: the recipe of the demo's NCF run named
    first, its data, its run folder, ``--batch``'s scaled steps, then the options given (which
    change the recipe's)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="an NCF run of the recipe, e.g. box_ncf")
    parser.add_argument("--batch", type=int, default=None,
                        help="training examples per step, the schedule the same in views")
    args, options = parser.parse_known_args(argv)
    try:
        cfg = recipe_ncf_run(DATA, RUNS, args.run)
    except ValueError as error:
        parser.error(str(error))
    recipe = DemoRecipe().pose_recipe("ncf", cfg.obj_ids[0])
    line = ["--recipe", recipe, "--dataset", cfg.dataset, "--split", cfg.split, "--obj-ids",
            ",".join(map(str, cfg.obj_ids)), "--val-split", str(cfg.val_split), "--out",
            str(RUNS / f"{args.run}_near"), "--resume"]  # fmt: skip
    if args.batch is not None:
        scaled = same_views(cfg, args.batch, parser)
        for field in ("batch_size", "steps", "warmup_steps", "val_every", "checkpoint_every",
                      "log_every"):  # fmt: skip
            line += [f"--{field.replace('_', '-')}", str(getattr(scaled, field))]
    return line + options  # given last: the last of an option given twice counts


def same_views(cfg: TrainConfig, batch: int, parser: argparse.ArgumentParser) -> TrainConfig:
    """``cfg`` with ``batch`` examples per step and its step counts scaled by the old batch over
    ``batch``: the schedule and the validations fall at the same views seen (checkpoints and log
    rows, which do not change the learning, at the nearest step)."""
    if batch < 1:
        parser.error(f"--batch must be at least 1, got {batch}")
    for field in ("steps", "warmup_steps", "val_every"):
        if (cfg.batch_size * getattr(cfg, field)) % batch:
            parser.error(f"--batch {batch} does not divide the recipe's {field} "
                         f"({getattr(cfg, field)} steps of {cfg.batch_size}) into whole steps")

    def scaled(steps: int) -> int:
        return max(1, round(cfg.batch_size * steps / batch))

    return dataclasses.replace(cfg, batch_size=batch, steps=scaled(cfg.steps),
                               warmup_steps=scaled(cfg.warmup_steps),
                               val_every=scaled(cfg.val_every),
                               checkpoint_every=scaled(cfg.checkpoint_every),
                               log_every=scaled(cfg.log_every))  # fmt: skip


if __name__ == "__main__":
    main()
