"""One lever on the recipe: a demo NCF run (``DemoRecipe``, as ``train_demo_weights.py``
trains it) with another λ_n for its near-surface head (``--near-weight``; the recipe's is 0.1,
0 is the paper's field without the head; ``--delta``: the head's own δ; ``--along-rays N``:
N query-point candidates on the camera rays through the surface, the ruler's recipe, on
another object; ``--preset``: another network, e.g. ``zoom-large``, a capacity lever; ``--lr``:
another peak learning rate of the cosine schedule; ``--optimizer``: AdamW (PyTorch's decoupled
weight decay of 0.01) in place of the recipe's Adam; ``--warmup N``: N steps of linear warm-up
in place of the recipe's 500; ``--per-view N``: N query points per
training example instead of the recipe's 1,024 (more supervision per image for the same
image network's cost); ``--batch N``: N training examples per step instead of the recipe's 16,
with the schedule unchanged in views (its steps, warm-up and validation, checkpoint and log
intervals scaled by 16 / N); ``--seed``: another training seed, the same recipe, for the spread
between two runs of it; ``--init-from RUN``: start from another run's weights, e.g. another
object's shipped NCF, a transfer lever), into
outputs/levers/RUN_near (or ``--out``: another setting's run beside it). The learning curve
(val.csv: coordinate and SDF errors and pose recall on 48 held-out instances, against steps,
views and seconds) sits beside the shipped run's, ncf/weights/RUN/val.csv; ``run_draws.sh``
scores it on the four test draws and ``experiments/near_surface.py`` places its
correspondences against the GT. The head was measured with it before it joined the recipe:
``--weight 0.1`` on each object, against the shipped runs of then, which had none
(docs/training.md §4).

    experiments/demo_data.sh                                         # the training data (once)
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 1 [--steps N]
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py ruler_ncf --weight 0.3 \
        --out outputs/levers/ruler_ncf_near0.3
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --delta 2.5 --out outputs/levers/box_ncf_near-delta2.5    # the head's own δ, mm
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --along-rays 4000 --precision fp32 --out outputs/levers/box_ncf_near-rays
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --preset zoom-large --precision fp32 --out outputs/levers/box_ncf_near-large
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --lr 2e-3 --out outputs/levers/box_ncf_near-lr2e-3
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py ruler_ncf --weight 0.1 \
        --lr 2e-3 --out outputs/levers/ruler_ncf_near-lr2e-3
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --out outputs/levers/box_ncf_near-bf16                # the recipe in bf16: a control
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py ruler_ncf --weight 0.1 \
        --preset zoom-96-large --out outputs/levers/ruler_ncf_near-large
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --seed 1 --out outputs/levers/box_ncf_near-bf16-seed1  # beside the control: the spread
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --per-view 2048 --steps 10000 --out outputs/levers/box_ncf_near-pv2048  # the same points
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --batch 32 --out outputs/levers/box_ncf_near-batch32   # 10,000 steps: the same views
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --init-from ncf/weights/pebble_ncf --out outputs/levers/box_ncf_near-from-pebble
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --lr 3e-3 --out outputs/levers/box_ncf_near-lr3e-3
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --optimizer adamw --out outputs/levers/box_ncf_near-adamw  # beside the bf16 control
    OMP_NUM_THREADS=2 .venv/bin/python experiments/near_head.py box_ncf --weight 0.1 \
        --warmup 2000 --out outputs/levers/box_ncf_near-warmup2000

Resumable: rerun the same command (with a larger --steps to go on past the recipe's budget).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import get_args

from ncf.app.demo import recipe_ncf_run
from ncf.config import PRESETS, OptimizerName, Precision, TrainConfig
from ncf.errors import DataError
from ncf.training.loop import train

DATA = Path("outputs/demo_training/data")
RUNS = Path("outputs/levers")


def main() -> None:
    cfg, shipped, parser = lever_config()

    def show(log) -> None:
        print(f"\r{cfg.out}: {log.step}/{cfg.steps}", end="", flush=True)

    try:
        train(cfg, resume=True, progress=show)
    except DataError as error:
        parser.exit(2, f"error: {error}\n")
    print(f"\n{cfg.out}: val.csv beside ncf/weights/{shipped}/val.csv")


def lever_config(
    argv: list[str] | None = None,
) -> tuple[TrainConfig, str, argparse.ArgumentParser]:
    """The lever's run config from the command line ``argv`` (default: ``sys.argv``): the
    recipe's NCF run with the named settings changed; that run's name; the parser (for its
    errors)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="an NCF run of the recipe, e.g. box_ncf")
    parser.add_argument("--weight", type=float, required=True, help="λ_n (the recipe's: 0.1)")
    parser.add_argument("--delta", type=float, default=None,
                        help="the head's own δ, mm (default: the SDF's, 5)")
    parser.add_argument("--along-rays", type=int, default=None,
                        help="query-point candidates on the rays through the surface "
                             "(default: the recipe's for the object; the ruler's: 4000)")
    parser.add_argument("--per-view", type=int, default=None,
                        help="query points per training example (default: the recipe's, 1024)")
    parser.add_argument("--batch", type=int, default=None,
                        help="training examples per step (default: the recipe's, 16); the "
                             "schedule stays the same in views")
    parser.add_argument("--steps", type=int, default=None,
                        help="default: the recipe's (with --batch: the same views)")
    parser.add_argument("--lr", type=float, default=None,
                        help="the cosine schedule's peak learning rate (default: the recipe's)")
    parser.add_argument("--optimizer", choices=get_args(OptimizerName), default=None,
                        help="default: the recipe's, adam")
    parser.add_argument("--warmup", type=int, default=None,
                        help="steps of linear learning-rate warm-up (default: the recipe's, 500)")
    parser.add_argument("--seed", type=int, default=None,
                        help="the training seed (default: the recipe's, 0; validation is the same "
                             "for every seed)")
    zoom_presets = [name for name, model in PRESETS.items() if model.zoom is not None]
    parser.add_argument("--preset", choices=zoom_presets, default=None,
                        help="the network (default: the recipe's for the object)")  # fmt: skip
    parser.add_argument("--precision", choices=get_args(Precision), default=None,
                        help="default: the recipe's, auto (bf16 where the CPU computes it); "
                             "fp32 to compare with a run trained so")
    parser.add_argument("--init-from", default=None,
                        help="a run folder whose weights start the run (ncf train --init-from), "
                             "e.g. another object's shipped NCF: a transfer lever")
    parser.add_argument("--out", type=Path, default=None, help="default: outputs/levers/RUN_near")
    args = parser.parse_args(argv)
    try:
        cfg = recipe_ncf_run(DATA, RUNS, args.run)
    except ValueError as error:
        parser.error(str(error))
    out = args.out or RUNS / f"{args.run}_near"
    if args.batch is not None:
        cfg = same_views(cfg, args.batch, parser)
    cfg = dataclasses.replace(cfg, near_weight=args.weight, near_delta=args.delta, out=str(out),
                              steps=args.steps or cfg.steps, preset=args.preset or cfg.preset,
                              precision=args.precision or cfg.precision,
                              lr=args.lr or cfg.lr, optimizer=args.optimizer or cfg.optimizer,
                              warmup_steps=cfg.warmup_steps if args.warmup is None else args.warmup,
                              seed=cfg.seed if args.seed is None else args.seed,
                              init_from=args.init_from)  # fmt: skip
    if args.warmup is not None and not 0 <= args.warmup < cfg.steps:
        parser.error(f"--warmup must be in 0…{cfg.steps - 1} steps, got {args.warmup}")
    if args.per_view is not None and args.per_view < 1:
        parser.error(f"--per-view must be at least 1, got {args.per_view}")
    samples = {name: value for name, value in (("along_rays", args.along_rays),
                                               ("per_view", args.per_view)) if value is not None}
    if samples:
        zoom_samples = dataclasses.replace(cfg.zoom_samples, **samples)
        cfg = dataclasses.replace(cfg, zoom_samples=zoom_samples)
    return cfg, args.run, parser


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
