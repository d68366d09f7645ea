"""Command-line argument types and parsers shared by the commands of :mod:`ncf.app.cli`."""

from __future__ import annotations

import ast
import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from typer.core import TyperGroup
from typer.exceptions import TyperException

from ncf import __version__
from ncf.app.options import parse_pair
from ncf.errors import DataError


class OneLineErrors(TyperGroup):
    """The command group whose usage errors (a bad option value, an unknown option) are one
    line on stderr, ``error: ...`` naming the option, with exit code 2 — as every other bad
    input — instead of a framed panel."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):  # fmt: skip
        for command in [self, *self.commands.values()]:
            for param in command.params:
                _name_metavar(param)
            command.get_help_option = _flag_help(command.get_help_option)
        try:
            result = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except TyperException as error:
            if type(error).__name__ == "NoArgsIsHelpError":
                typer.echo(error.ctx.get_help())
                result = 0
            elif hasattr(error, "format_message"):
                typer.echo(f"error: {' '.join(error.format_message().split())}", err=True)
                result = 2
            else:
                raise
        except typer.Abort as error:
            typer.echo("aborted", err=True)
            result = 130 if isinstance(error.__cause__, KeyboardInterrupt) else 1
        if not standalone_mode:
            return result
        sys.exit(result if isinstance(result, int) else 0)


LITERAL = "typing.Literal["
"""How typer names a Literal option's type (its choices follow)."""
METAVARS = {"int": "INTEGER", "float": "NUMBER", "str": "TEXT", "path": "PATH"}


def _name_metavar(param) -> None:
    """A word for an option's value in --help (PATH, NUMBER, ...) instead of ``<path>``, and
    none for a flag."""
    if getattr(param, "is_flag", False) or getattr(param, "is_bool_flag", False):
        param.metavar = " "
    elif param.metavar is None and hasattr(param, "bare_type"):
        kind = str(param.bare_type())
        if kind.startswith(LITERAL) and kind.endswith("]"):  # the choices, as a user types them
            choices = ast.literal_eval(f"({kind[len(LITERAL) : -1]},)")
            param.metavar = "|".join(map(str, choices))
            return
        param.metavar = METAVARS.get(kind.lower(), kind.upper())


def _flag_help(get_help_option):
    def patched(ctx):
        option = get_help_option(ctx)
        if option is not None:
            _name_metavar(option)
        return option

    return patched


def given(ctx: typer.Context, name: str) -> bool:
    """Whether the option of parameter ``name`` was given on the command line (not a default
    or an environment variable). By the source's name: typer carries its own click."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name == "COMMANDLINE"


def fail(message: str) -> typer.Exit:
    """Prints ``error: message`` on stderr; raise the result (exit code 2)."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def reports_bad_input(command: Callable) -> Callable:
    """Turns DataError into a one-line message on stderr and exit code 2 (no traceback)."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except DataError as err:
            raise fail(str(err)) from None

    return wrapper


def _four_numbers(text: str, option: str, names: str) -> tuple[float, ...]:
    """'a,b,c,d' → four floats; DataError naming ``option`` (and the ``names`` expected)."""
    try:
        a, b, c, d = (float(v) for v in text.split(","))
    except ValueError:
        raise DataError(option, None, f"expected {names}, got {text!r}") from None
    return a, b, c, d


def intrinsics(text: str) -> np.ndarray:
    """'fx,fy,cx,cy' → K (3, 3); DataError naming --K otherwise."""
    fx, fy, cx, cy = _four_numbers(text, "--K", "fx,fy,cx,cy")
    if not all(np.isfinite([fx, fy, cx, cy])) or fx <= 0 or fy <= 0:
        raise DataError("--K", None, f"need finite numbers and positive focal lengths: {text!r}")
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def depth_range(text: str | None) -> tuple[float, float] | None:
    return None if text is None else parse_pair("depth_range", text, tuple[float, float])


def box(text: str) -> tuple[float, float, float, float]:
    """'x,y,w,h' → a box in pixels, finite, of positive size."""
    x, y, w, h = _four_numbers(text, "--box", "x,y,w,h")
    if not all(np.isfinite([x, y, w, h])) or w <= 0 or h <= 0:
        raise DataError("--box", None, f"need finite numbers and a positive size: {text!r}")
    return x, y, w, h


Folder = Annotated[Path, typer.Argument(help="BOP dataset folder.", metavar="DATASET")]
DatasetOption = Annotated[Path | None, typer.Option(help="BOP dataset folder.")]
DepthRange = Annotated[str | None, typer.Option(
    help="NEAR,FAR camera Z to search, mm (default: the run's training range).",
    metavar="NEAR,FAR")]  # fmt: skip
ObjId = Annotated[int | None, typer.Option(help="The object (default: the run's first).")]
Image = Annotated[Path | None, typer.Option(help="An RGB image instead of a dataset.")]
Models = Annotated[Path | None, typer.Option(
    help="BOP models folder for runs shipped without their meshes (the LM-O runs; default: "
         "--dataset's models).")]  # fmt: skip
Intrinsics = Annotated[str | None, typer.Option("--K", help="fx,fy,cx,cy of --image, pixels.",
                                                metavar="FX,FY,CX,CY")]  # fmt: skip
Box = Annotated[str | None, typer.Option(
    help="Zoom-mode runs on --image: the object's box x,y,w,h (default: the detector run's).",
    metavar="X,Y,W,H")]  # fmt: skip
Runs = Annotated[list[Path], typer.Option(
    "--run", help="Run folder of `ncf train`; repeat for several (one per object, or a "
    "multi-object run, and a detector run for zoom mode).", metavar="RUN")]  # fmt: skip
Detections = Annotated[str | None, typer.Option(
    help="Zoom-mode runs: a BOP detections JSON, or 'gt' (GT boxes: an oracle); default: the "
    "detector among the --run folders.", metavar="FILE|gt")]  # fmt: skip
Split = Annotated[str, typer.Option(help="Split folder.")]
Targets = Annotated[Path | None, typer.Option(
    help="Targets file (default: DATASET/test_targets_bop19.json).")]  # fmt: skip
SaveCorrespondences = Annotated[Path | None, typer.Option(
    help="Folder for correspondences (for `ncf analyze`).")]  # fmt: skip
Strict = Annotated[bool, typer.Option(help="Refuse a dataset whose models differ from the runs'.")]
Threshold = Annotated[float | None, typer.Option(
    help="Heatmap peaks scoring below this (0 to 1) are no detections; 0: every peak, at most "
         "max_per_object per object (default: the run's).")]  # fmt: skip


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"ncf {__version__}")
        raise typer.Exit()


Version = Annotated[bool, typer.Option("--version", callback=_print_version, is_eager=True,
                                       help="Print the version and exit.")]  # fmt: skip
