"""The ``ncf`` command line: parse options, call the library, print.

One module per command group: :mod:`~ncf.app.cli.data` (one's own data),
:mod:`~ncf.app.cli.estimation` (trained runs: estimate, detect, visualize, defaults),
:mod:`~ncf.app.cli.scores` (evaluate, analyze), :mod:`~ncf.app.cli.train` (training) and
:mod:`~ncf.app.cli.demo`; this module gathers their commands into ``app`` in the order a user
meets them. Options that are config fields are generated from :mod:`ncf.config`
(:mod:`ncf.app.options`). Bad input gives one line on stderr naming the file or option and the
field, and exit code 2.
"""

from __future__ import annotations

import os
import sys

import typer
from typer import rich_utils

from ncf.app import arguments as arg
from ncf.app.cli import data, demo, estimation, scores, train

PIPED_HELP_WIDTH = 160
"""The width of ``--help`` when it is not printed to a terminal (a terminal's own width
otherwise; COLUMNS or TERMINAL_WIDTH override both)."""

app = typer.Typer(
    cls=arg.OneLineErrors,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Neural Correspondence Field: 6DoF object pose from one RGB image, BOP datasets.",
)


@app.callback()
def main_options(version: arg.Version = False) -> None:
    """Neural Correspondence Field: 6DoF object pose from one RGB image, BOP datasets."""


COMMAND_ORDER = (
    "demo", "estimate", "detect", "visualize", "evaluate", "analyze", "synth", "objects",
    "photos", "pretrained", "preview", "train", "snapshot", "defaults", "info", "check-dataset",
    "toy-dataset",
)  # fmt: skip
"""``ncf --help`` lists the commands in the order a user meets them: the demo, a shipped model
on one's own images and its scores, one's own data, training, then the tools."""
for group in (data, demo, estimation, scores, train):
    app.registered_commands += group.commands.registered_commands
app.registered_commands.sort(key=lambda command: COMMAND_ORDER.index(command.name))

if not sys.stdout.isatty() and not ({"COLUMNS", "TERMINAL_WIDTH"} & set(os.environ)):
    rich_utils.MAX_WIDTH = PIPED_HELP_WIDTH  # help into a file or a pager: not cut to 80


def main() -> None:
    app()
