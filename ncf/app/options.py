"""Command-line options generated from the config dataclasses, so each default, type, choice and
help text is declared once (in :mod:`ncf.config`).

:func:`config_options` turns a dataclass's fields into typer options — a field ``batch_size: int =
4`` with a docstring line below it becomes ``--batch-size`` with that help and default; a
``Literal`` becomes a choice that ``--help`` lists; a ``tuple[int, ...]`` a comma-separated list.
:func:`build` turns the parsed values back into the dataclass, refusing non-finite or
out-of-range numbers (the bounds in the field's metadata) with one line naming the option.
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

from ncf.config.bounds import NON_NEGATIVE, Bounds
from ncf.errors import DataError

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


def field_bounds(f: dataclasses.Field) -> Bounds:
    """The valid range of a config field: its metadata's (:mod:`ncf.config.bounds`)."""
    return f.metadata.get("bounds", NON_NEGATIVE)


def field_flag(f: dataclasses.Field, prefix: str = "") -> str:
    """The option of a config field: its metadata's ``flag``, else ``--prefix-field-name``."""
    return f.metadata.get("flag") or _option(prefix + f.name)


def config_options(cls: type, skip: tuple[str, ...] = (), prefix: str = "",
                   defaults: Any = None, not_required: tuple[str, ...] = (),
                   only: frozenset[str] | None = None, overrides: bool = False,
                   ) -> list[inspect.Parameter]:  # fmt: skip
    """Keyword parameters (typer options) for the fields of dataclass ``cls`` (nested config
    dataclasses too, their options prefixed by the field's name), or its fields in ``only``.
    The fields in ``not_required`` have no default but are optional options (None when not
    given): the command finds them elsewhere, e.g. in a run it resumes. With ``overrides``
    every option is None when not given: it changes a stored config (:func:`given_fields`)."""
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    params = []
    for f in dataclasses.fields(cls):
        kind, optional = _plain(hints[f.name])
        if f.name in skip or (only is not None and f.name not in only):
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
        if overrides:
            required, default, optional = False, None, True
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
        flag = field_flag(f, prefix)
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


def check_number(value: float, option: str, bounds: Bounds = NON_NEGATIVE) -> None:
    """DataError naming ``option`` when ``value`` is a number that is not finite or out of
    ``bounds``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    problem = bounds.problem(value)
    if problem:
        raise DataError(option, None, problem)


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
            if "bounds" in f.metadata:
                for number in value:
                    check_number(number, field_flag(f, prefix), field_bounds(f))
        elif value is not None:
            check_number(value, field_flag(f, prefix), field_bounds(f))
        kwargs[f.name] = value
    return cls(**kwargs)


def given_fields(cls: type, values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{field: value} of the options of :func:`config_options` (``overrides``) that were given,
    each checked against its field's bounds."""
    given = {}
    for f in dataclasses.fields(cls):
        value = values.get(prefix + f.name)
        if value is not None:
            check_number(value, field_flag(f, prefix), field_bounds(f))
            given[f.name] = value
    return given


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
