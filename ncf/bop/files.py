"""Atomic file writes and BOP-style JSON.

A write goes to a temporary file beside the target and is renamed over it, so a reader (or an
interrupted run) never sees a half-written file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ncf.errors import DataError


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yields a temporary path beside ``path``; renames it onto ``path`` if the block succeeds.

    The temporary name keeps the target's suffix, so writers that pick a format from the file
    extension (images) work unchanged. The file gets the mode a plain ``open`` would give it
    (0666 less the umask, e.g. 0644): mkstemp's private 0600 would make datasets and results
    unreadable to collaborators and servers. The mode is set after the block, since some writers
    replace the file with one of their own (safetensors' ``save_file`` makes it 0600).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | Path, text: str) -> None:
    """Writes ``text`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def load_json(path: str | Path) -> Any:
    """Reads JSON, turning digit-string keys (e.g. ``"3"``, ``"-1"``) into ints at every level.

    This is bop_toolkit's ``load_json(keys_to_int=True)``.

    Raises:
        DataError: the file is missing or is not valid JSON (with line and column).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(path, None, "file not found") from None
    except OSError as err:
        raise DataError(path, None, f"cannot read: {err.strerror}") from None
    except UnicodeDecodeError:
        raise DataError(path, None, "not a text file (invalid UTF-8)") from None
    try:
        return json.loads(text, object_pairs_hook=_int_keys)
    except json.JSONDecodeError as err:
        raise DataError(
            path, None, f"malformed JSON at line {err.lineno} col {err.colno}: {err.msg}"
        ) from None
    except RecursionError:
        raise DataError(path, None, "JSON nested too deeply") from None


def _int_keys(pairs: list[tuple[str, Any]]) -> dict:
    return {_maybe_int(k): v for k, v in pairs}


def _maybe_int(key: str) -> int | str:
    body = key[1:] if key.startswith("-") else key
    return int(key) if body.isascii() and body.isdigit() else key


def save_json(path: str | Path, content: Any) -> None:
    """Writes JSON the way bop_toolkit's ``save_json`` does, atomically.

    A dict gets one top-level key per line (keys sorted, ints numerically), a list one element
    per line; nested values are written with sorted keys; ``inf`` is written as ``Infinity``.
    """
    if isinstance(content, dict):
        items = sorted(content.items(), key=lambda kv: kv[0])
        body = ",\n".join(f'  "{k}": {_dumps(v)}' for k, v in items)
        text = "{\n" + body + ("\n" if items else "") + "}"
    elif isinstance(content, list):
        body = ",\n".join(f"  {_dumps(v)}" for v in content)
        text = "[\n" + body + ("\n" if content else "") + "]"
    else:
        text = _dumps(content)
    write_text(path, text)


def _dumps(value: Any) -> str:
    return json.dumps(_plain(value), sort_keys=True)


def _plain(value: Any) -> Any:
    """numpy scalars and arrays → Python numbers and lists (json cannot write numpy types)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
