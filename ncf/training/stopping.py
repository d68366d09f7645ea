"""When a training run stops before its last step: a time limit, SIGTERM or SIGINT.

A run that is asked to stop ends the step it is in, writes a checkpoint and returns; the caller
(``ncf train``) prints the command that continues it and exits with :attr:`StopRequest.exit_code`
(0 for the time limit, 143 for SIGTERM, 130 for SIGINT, as a shell reports signals). A second
SIGINT aborts at once. Under DDP every process asks the others at each step
(:meth:`StopRequest.agreed`), so all of them stop after the same step.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterator

import torch
import torch.distributed as dist

TIME_LIMIT, SIGTERM, SIGINT = "time limit", "SIGTERM", "SIGINT"
REASONS = (TIME_LIMIT, SIGTERM, SIGINT)
"""Why a run stopped early, in the order :meth:`StopRequest.agreed` ranks them (the last wins)."""
EXIT_CODES = {TIME_LIMIT: 0, SIGTERM: 128 + signal.SIGTERM, SIGINT: 128 + signal.SIGINT}


def process_start() -> float:
    """This process's start on the :func:`time.monotonic` clock (Linux: read from /proc, so that
    the imports before any of our code count too; elsewhere the import of this module)."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime", encoding="ascii") as f:
            uptime = float(f.read().split()[0])
        started_after_boot = int(fields[19]) / os.sysconf("SC_CLK_TCK")
        return time.monotonic() - (uptime - started_after_boot)
    except (OSError, ValueError, IndexError):
        return _IMPORTED


_IMPORTED = time.monotonic()


class StopRequest:
    """Whether training should stop after the current step, and why.

    Args:
        time_limit_s: stop once this many seconds have passed since ``started`` (None: never).
        started: the :func:`time.monotonic` reading the limit counts from (default: the start
            of this process, :func:`process_start`).
    """

    def __init__(self, time_limit_s: float | None = None, started: float | None = None) -> None:
        self.deadline = None
        if time_limit_s is not None:
            self.deadline = (process_start() if started is None else started) + time_limit_s
        self.signalled: str | None = None
        self.reason: str | None = None
        """Set by the training loop when it stopped early (one of :data:`REASONS`)."""
        self.step: int | None = None
        """The step the run stopped at (its checkpoint's)."""

    def requested(self, step: int) -> str | None:
        """Why the run should stop after ``step`` (1-based, the step just trained), if it
        should. Subclasses (tests) may stop at a given step."""
        if self.signalled is not None:
            return self.signalled
        if self.deadline is not None and time.monotonic() >= self.deadline:
            return TIME_LIMIT
        return None

    def agreed(self, step: int, world: int, device: torch.device) -> str | None:
        """:meth:`requested`, the same in every DDP process: the strongest reason any of them
        has (a signal over the time limit), so that all stop after the same step."""
        mine = self.requested(step)
        if world <= 1:
            return mine
        code = torch.tensor([0 if mine is None else REASONS.index(mine) + 1], device=device)
        dist.all_reduce(code, op=dist.ReduceOp.MAX)
        return None if int(code) == 0 else REASONS[int(code) - 1]

    def stopped(self, reason: str, step: int) -> None:
        self.reason, self.step = reason, step

    @property
    def exit_code(self) -> int:
        """The process's exit code: 0 when the run finished or met its time limit, 128 + the
        signal's number when a signal stopped it."""
        return 0 if self.reason is None else EXIT_CODES[self.reason]

    @contextlib.contextmanager
    def catching_signals(self, notify: Callable[[str], None] = lambda name: None,
                         ) -> Iterator[StopRequest]:  # fmt: skip
        """SIGTERM and a first SIGINT ask the run to stop (``notify`` is told the signal's
        name); a second SIGINT raises KeyboardInterrupt (abort now). The earlier handlers come
        back on exit. Outside the main thread, where Python cannot catch signals, nothing
        changes."""
        if not _in_main_thread():
            yield self
            return

        def on_signal(number: int, _frame) -> None:
            name = signal.Signals(number).name
            if name == SIGINT and self.signalled == SIGINT:
                raise KeyboardInterrupt
            if self.signalled is None:
                self.signalled = name
                notify(name)

        before = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield self
        finally:
            for number, handler in before.items():
                signal.signal(number, handler)


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def ignore_stop_signals(_worker_id: int = 0) -> None:
    """A DataLoader worker's ``worker_init_fn``: a terminal's Ctrl-C reaches every process of
    the group, and the workers must keep serving the step the main process is finishing."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
