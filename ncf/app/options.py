"""Command-line options generated from the config dataclasses, so each default, type, choice and
help text is declared once (in :mod:`ncf.config`).

:func:`config_options` turns a dataclass's fields into typer options — a field ``batch_size: int =
4`` with a docstring line below it becomes ``--batch-size`` with that help and default; a
``Literal`` becomes a choice that ``--help`` lists; a ``tuple[int, ...]`` a comma-separated list.
:func:`build` turns the parsed values back into the dataclass, refusing non-finite or
out-of-range numbers with one line naming the option.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import textwrap
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal, get_args, get_origin

import typer

from ncf.errors import DataError

#: Numeric fields must be finite and ≥ 0 (counts, sizes, lengths, angles) unless listed in
#: SIGNED; these must be > 0, and these at least a given value.
SIGNED: set[str] = set()
MINIMUM: dict[str, float] = {
    "steps": 1, "batch_size": 1, "checkpoint_every": 1, "log_every": 1, "workers": 0,
    "val_every": 1, "val_examples": 0, "val_poses": 0, "warmup_steps": 0, "roll_deg": 0,
    "jitter_shift": 0, "jitter_scale": 0, "levels": 0, "iterations": 1, "chunk": 1,
    "min_inliers": 3, "seed": 0,
}  # fmt: skip
POSITIVE = {"lr", "step_mm", "threshold_mm", "threshold_px", "epochs", "per_view", "ball_radius",
            "num_images", "scene_size", "width", "height", "supersample", "depth_scale",
            "size", "fill", "cells", "depth_extent", "focal", "zoom_cells",
            "zoom_depth_extent", "near_delta", "time_limit"}  # fmt: skip
MAXIMUM: dict[str, float] = {
    "roll_deg": 180.0, "levels": 4, "jitter_scale": 0.9, "occluded_share": 1.0,
    "partial_view_share": 1.0, "ground_plane_share": 1.0, "photo_share": 1.0, "blur_share": 1.0,
    "fill": 1.0, "detection_threshold": 1.0,
}  # fmt: skip
OPEN_UNIT = {"confidence", "near_probability"}
"""Fields that must lie strictly between 0 and 1."""

METAVARS = {int: "INTEGER", float: "NUMBER", str: "TEXT"}
ALIASES = {"obj_ids": ("--obj-id",)}
"""Other spellings an option accepts."""


def field_docs(cls: type) -> dict[str, str]:
    """{field: the docstring written under it} for a dataclass (read from its source)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, after in zip(body, [*body[1:], None], strict=True):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            if isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant):
                docs[node.target.id] = " ".join(str(after.value.value).split())
    return docs


def _plain(kind: Any) -> tuple[Any, bool]:
    """(the type without None, whether None is allowed)."""
    if get_origin(kind) in (typing.Union, types.UnionType):
        args = [a for a in get_args(kind) if a is not type(None)]
        return args[0], len(args) < len(get_args(kind))
    return kind, False


def _is_int_tuple(kind: Any) -> bool:
    return get_origin(kind) is tuple and get_args(kind) == (int, ...)


def _is_pair(kind: Any) -> bool:
    return get_origin(kind) is tuple and len(get_args(kind)) == 2 and ... not in get_args(kind)


NESTED = "__"
"""A nested config's field ``samples.inside`` is the parameter ``samples__inside``, the option
``--samples-inside``."""


def config_options(cls: type, skip: tuple[str, ...] = (), prefix: str = "",
                   defaults: Any = None, not_required: tuple[str, ...] = (),
                   ) -> list[inspect.Parameter]:  # fmt: skip
    """Keyword parameters (typer options) for the fields of dataclass ``cls`` (nested config
    dataclasses too, their options prefixed by the field's name). The fields in
    ``not_required`` have no default but are optional options (None when not given): the
    command finds them elsewhere, e.g. in a run it resumes."""
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    params = []
    for f in dataclasses.fields(cls):
        kind, optional = _plain(hints[f.name])
        if f.name in skip:
            continue
        if dataclasses.is_dataclass(kind):
            inner = kind() if defaults is None else getattr(defaults, f.name)
            params += config_options(kind, prefix=f"{prefix}{f.name}{NESTED}", defaults=inner)
            continue
        name = prefix + f.name
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        default = ... if required else f.default
        if required and f.name in not_required:
            required, default, optional = False, None, True
        if defaults is not None:
            required, default = False, getattr(defaults, f.name)
        help_text = docs.get(f.name, "")
        if get_origin(kind) is Literal:
            annotation, metavar = kind, "|".join(get_args(kind))
        elif _is_int_tuple(kind):
            annotation, metavar = str, "ID[,ID...]"
            default = default if required or default is None else ",".join(map(str, default))
        elif _is_pair(kind):
            annotation, metavar = str, "LOW,HIGH"
            default = default if required or default is None else ",".join(map(_num, default))
        elif kind is bool:
            annotation, metavar = bool, None
        elif kind in (int, float, str, Path):
            annotation, metavar = kind, METAVARS.get(kind, "PATH")
        else:  # arrays and the like have no command-line form
            continue
        if optional:
            annotation = annotation | None
        flag = _option(name)
        if kind is bool:  # --augment / --no-augment: a default of True must be switchable off
            flag = f"{flag}/--no-{flag[2:]}"
        option = typer.Option(flag, *ALIASES.get(name, ()), help=help_text,
                              metavar=metavar, show_default=not required)  # fmt: skip
        annotated = Annotated[annotation, option]
        params.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default,
                                        annotation=annotated))  # fmt: skip
    return params


def _num(value: float) -> str:
    return f"{value:g}"


def parse_pair(name: str, text: str, kind: Any) -> tuple:
    """'300,700' → (300.0, 700.0) (ints for an int pair), low ≤ high, both finite and ≥ 0 for
    lengths and counts."""
    element = get_args(kind)[0]
    try:
        low, high = (element(v) for v in str(text).split(","))
    except ValueError:
        why = f"expected two numbers LOW,HIGH, got {text!r}"
        raise DataError(_option(name), None, why) from None
    for value in (low, high):
        if not math.isfinite(value):
            raise DataError(_option(name), None, f"must be finite numbers, got {text!r}")
    if name in DISTANCE_PAIRS:
        if not 0 < low < high:
            raise DataError(_option(name), None, f"need 0 < NEAR < FAR, got {text!r}")
    elif name.rsplit(NESTED, 1)[-1] not in SIGNED_PAIRS and low < 0:
        raise DataError(_option(name), None, f"need 0 ≤ LOW, got {text!r}")
    elif low > high:
        raise DataError(_option(name), None, f"need LOW ≤ HIGH, got {text!r}")
    return low, high


#: Pairs of distances (mm) from the camera: 0 < near < far; pairs that may be negative (angles).
DISTANCE_PAIRS = {"depth_range"}
SIGNED_PAIRS = {"azimuth_range", "elevation_range"}


def _option(name: str) -> str:
    return "--" + name.replace(NESTED, "-").replace("_", "-")


def check_number(name: str, value: float, option: str | None = None) -> None:
    """DataError naming ``option`` (default ``--name``) when ``value`` is not finite or out of
    the range of the field ``name``."""
    option = option or _option(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if not math.isfinite(value):
        raise DataError(option, None, f"must be a finite number, got {value}")
    if name in POSITIVE and value <= 0:
        raise DataError(option, None, f"must be > 0, got {value:g}")
    if name in MINIMUM and value < MINIMUM[name]:
        raise DataError(option, None, f"must be ≥ {MINIMUM[name]:g}, got {value:g}")
    if name not in SIGNED and value < 0:
        raise DataError(option, None, f"must be ≥ 0, got {value:g}")
    if name in MAXIMUM and value > MAXIMUM[name]:
        raise DataError(option, None, f"must be ≤ {MAXIMUM[name]:g}, got {value:g}")
    if name in OPEN_UNIT and not 0 < value < 1:
        raise DataError(option, None, f"must lie in (0, 1), got {value:g}")


def parse_ids(name: str, text: str) -> tuple[int, ...]:
    """'1,2,4' → (1, 2, 4); DataError naming the option otherwise."""
    try:
        ids = tuple(int(v) for v in str(text).split(","))
    except ValueError:
        why = f"expected comma-separated integers, got {text!r}"
        raise DataError(_option(name), None, why) from None
    if any(i < 0 for i in ids):
        raise DataError(_option(name), None, f"ids must be non-negative, got {text!r}")
    return ids


def build(cls: type, values: dict[str, Any], prefix: str = "", **fixed: Any) -> Any:
    """The dataclass ``cls`` from parsed option ``values`` (and ``fixed`` fields), numbers
    checked (:func:`check_number`), id lists and pairs parsed, nested configs built."""
    hints = typing.get_type_hints(cls)
    kwargs = dict(fixed)
    for f in dataclasses.fields(cls):
        kind = _plain(hints[f.name])[0]
        if f.name not in fixed and dataclasses.is_dataclass(kind):
            inner = f"{prefix}{f.name}{NESTED}"
            if any(key.startswith(inner) for key in values):
                kwargs[f.name] = build(kind, values, inner)
            continue
        if prefix + f.name not in values:
            continue
        value = values[prefix + f.name]
        if _is_int_tuple(kind) and value is not None:
            value = parse_ids(prefix + f.name, value)
        elif _is_pair(kind) and value is not None:
            value = parse_pair(prefix + f.name, value, kind)
        elif value is not None:
            check_number(f.name, value, _option(prefix + f.name))
        kwargs[f.name] = value
    return cls(**kwargs)


def _without_implicit_optional(hint: object) -> object:
    """``Annotated[X | None, ...]`` as written: Python 3.10's ``get_type_hints`` wraps a
    parameter whose default is None in ``Optional[...]``, which hides the ``Annotated`` metadata
    (the option's name and help) from typer."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) is typing.Union and type(None) in args:
        annotated = [a for a in args if typing.get_origin(a) is typing.Annotated]
        if len(annotated) == 1:
            return annotated[0]
    return hint


def with_options(*groups: list[inspect.Parameter]) -> Callable[[Callable], Callable]:
    """Gives a command function the generated options (after its own parameters); the
    function receives them as keyword arguments."""

    def decorate(fn: Callable) -> Callable:
        hints = typing.get_type_hints(fn, include_extras=True)  # postponed annotations resolved
        parameters = inspect.signature(fn).parameters.values()
        own = [p.replace(annotation=_without_implicit_optional(hints.get(p.name, p.annotation)))
               for p in parameters if p.kind != p.VAR_KEYWORD]  # fmt: skip
        seen = {p.name for p in own}
        extra = [p for group in groups for p in group if p.name not in seen]
        fn.__signature__ = inspect.Signature([*own, *extra])  # type: ignore[attr-defined]
        return fn

    return decorate
