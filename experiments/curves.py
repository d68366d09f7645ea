"""Learning curves of training runs: validation errors and pose recall against views seen.

Reads each run's val.csv (and log.csv for the training views per second) and prints one row per
run — the last validation and the best pose recall — and, with ``--plot``, draws the
coordinate error and the pose recall against training views for all runs in one PNG.

    .venv/bin/python experiments/curves.py outputs/final/ncf outputs/final/ncf_jitter10 \\
        [--names NCF "jitter ±10 %"] [--plot docs/curves.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ncf.runs import read_csv


def views_per_second(run: Path) -> float:
    """Training views per second over the logged steps (validation excluded)."""
    rows = read_csv(run / "log.csv")
    val = read_csv(run / "val.csv")
    if len(rows) < 2 or not val:
        return float("nan")
    batch = val[-1]["views"] / val[-1]["step"]
    first, last = rows[0], rows[-1]
    seconds = last["seconds"] - first["seconds"]
    return (last["step"] - first["step"]) * batch / seconds if seconds > 0 else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--names", nargs="*")
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    names = args.names or [run.name for run in args.runs]
    curves = {name: read_csv(run / "val.csv") for name, run in zip(names, args.runs, strict=True)}
    print(f"{'run':>24} {'views':>9} {'hours':>6} {'views/s':>8} {'coord mm':>9} {'sdf mm':>7} "
          f"{'recall':>7} {'best recall':>12}")  # fmt: skip
    for (name, rows), run in zip(curves.items(), args.runs, strict=True):
        if not rows:
            print(f"{name:>24} (no validation yet)")
            continue
        last = rows[-1]
        key = "pose_recall_mssd" if "pose_recall_mssd" in last else "detection_recall"
        best = max(rows, key=lambda r: r.get(key, 0.0))
        print(f"{name:>24} {last['views']:>9.0f} {last['seconds'] / 3600:>6.2f} "
              f"{views_per_second(run):>8.1f} {last.get('coord_error_mm', float('nan')):>9.2f} "
              f"{last.get('sdf_error_mm', float('nan')):>7.2f} {last.get(key, 0):>7.3f} "
              f"{best.get(key, 0):>6.3f} @ {best['views'] / 1000:.0f}k")  # fmt: skip
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for name, rows in curves.items():
            if not rows or "coord_error_mm" not in rows[0]:
                continue
            views = [r["views"] / 1000 for r in rows]
            axes[0].plot(views, [r["coord_error_mm"] for r in rows], "o-", ms=3, label=name)
            axes[1].plot(views, [r.get("pose_recall_mssd", 0) for r in rows], "o-", ms=3,
                         label=name)  # fmt: skip
        axes[0].set(xlabel="training views (thousands)", ylabel="coordinate error, mm",
                    title="held-out near-surface coordinate error")  # fmt: skip
        axes[1].set(xlabel="training views (thousands)", ylabel="pose recall (MSSD < 0.1 d)",
                    title="held-out pose recall (GT boxes)", ylim=(0, 1))  # fmt: skip
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend()
        fig.tight_layout()
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
