"""ncf's cache folder: data that ncf derives or fetches and can make again (zoom mode's query
points, photographs from Debian's packages), never part of a dataset or a run."""

from __future__ import annotations

import os
from pathlib import Path


def cache_folder() -> Path:
    """``$NCF_CACHE``, else ``$XDG_CACHE_HOME/ncf``, else ``~/.cache/ncf``."""
    if os.environ.get("NCF_CACHE"):
        return Path(os.environ["NCF_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "ncf"
