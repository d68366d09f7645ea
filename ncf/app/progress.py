"""Progress of long commands: a tqdm bar on a terminal, plain lines in logs (SLURM, nohup, CI).

When stderr is not a terminal a line is printed every ``PERCENT`` % of a known total (every
``EVERY`` units of an unknown one) and at the end — once the job has run ``QUIET_SECONDS``, so
that short commands stay quiet; under DDP only rank 0 prints.
"""

from __future__ import annotations

import os
import sys
import time

from tqdm import tqdm

PERCENT = 10
EVERY = 100
QUIET_SECONDS = 5.0


class Progress:
    """``with Progress("train", "step", total) as bar: ... bar.update(done)``."""

    def __init__(self, description: str, unit: str, total: int | None = None,
                 stream=None, quiet_seconds: float = QUIET_SECONDS) -> None:  # fmt: skip
        self.description, self.unit, self.total = description, unit, total
        self.stream = stream or sys.stderr
        self.quiet = os.environ.get("RANK", "0") != "0"
        self.terminal = self.stream.isatty() and not self.quiet
        self.bar = None
        if self.terminal:
            self.bar = tqdm(total=total, desc=description, unit=unit, leave=False,
                            file=self.stream)  # fmt: skip
        self.done, self.printed, self.began = 0, -1, time.perf_counter()
        self.quiet_seconds, self.lines, self.last = quiet_seconds, 0, None
        self.postfix = ""

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, done: int, total: int | None = None) -> None:
        """Position ``done`` (of ``total``, when it becomes known)."""
        if total is not None:
            self.total = total
            if self.bar is not None:
                self.bar.total = total
        self.done = done
        if self.bar is not None:
            self.bar.n = done
            self.bar.refresh()
        elif not self.quiet and self._due():
            self._line()

    def step(self, log, terms: tuple[str, str] = ("coords", "sdf")) -> None:
        """A training step's :class:`ncf.training.loop.StepLog`, its two loss terms named
        ``terms`` (the method's: :data:`ncf.methods.registry.LOSS_TERMS`)."""
        first, second = terms
        self.postfix = f"loss {log.loss:.4f} ({first} {log.coords:.4f}, {second} {log.sdf:.4f})"
        if self.bar is not None:
            self.bar.set_postfix_str(self.postfix, refresh=False)
        self.update(log.step)

    def _due(self) -> bool:
        if time.perf_counter() - self.began < self.quiet_seconds or self.done == self.last:
            return False
        if self.total:
            mark = int(100 * self.done / self.total) // PERCENT
            due = mark != self.printed or self.done == self.total
        else:
            mark = self.done // EVERY
            due = mark != self.printed
        if due:
            self.printed = mark
        return due

    def _line(self) -> None:
        of = f"/{self.total}" if self.total else ""
        share = f" ({100 * self.done / self.total:.0f} %)" if self.total else ""
        seconds = time.perf_counter() - self.began
        extra = f" {self.postfix}" if self.postfix else ""
        print(f"{self.description}: {self.done}{of} {self.unit}{share} in {seconds:.0f} s{extra}",
              file=self.stream, flush=True)  # fmt: skip
        self.lines += 1
        self.last = self.done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.lines and self.done != self.last:  # the last position, if not printed yet
            self._line()

    @staticmethod
    def named(description: str, unit: str):
        """A callable(name, done, total) with one progress per name, each closing itself at
        its total (e.g. the preparation of a training and a validation split)."""
        bars: dict = {}

        def update(name: str, done: int, total: int) -> None:
            bars.setdefault(name, Progress.factory(f"{description} {name}", total, unit))(done)

        return update

    @staticmethod
    def factory(description: str, total: int | None = None, unit: str = "item"):
        """A callable(done, total=None) that reports progress (for library functions that
        take a progress callback); the bar closes when the total is reached."""
        progress = Progress(description, unit, total)

        def update(done: int, new_total: int | None = None, *rest) -> None:
            progress.update(done, new_total if isinstance(new_total, int) else None)
            if progress.total is not None and done >= progress.total:
                progress.close()

        return update
