"""The oracle's disk cache: one JSON file per search key, read and written by the driver only.

Directory: the ``cache_dir`` argument, else ``$CHATTER_GYM_ORACLE_CACHE``, else
``runs/oracle_cache/`` in the current directory. Files are written atomically (a temporary file
renamed), so a concurrent reader never sees half a file (docs/scale-out.md: what is cached where).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["CACHE_ENV_VAR", "default_cache_dir", "read_cached_oracle", "write_cached_oracle"]

CACHE_ENV_VAR = "CHATTER_GYM_ORACLE_CACHE"


def default_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV_VAR) or Path.cwd() / "runs" / "oracle_cache")


def _cache_path(key: str, cache_dir) -> Path:
    return Path(cache_dir or default_cache_dir()) / f"oracle-{key}.json"


def read_cached_oracle(key: str, cache_dir=None) -> dict | None:
    """The cached search of ``key`` in ``cache_dir`` (default :func:`default_cache_dir`), or None."""
    path = _cache_path(key, cache_dir)
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    return data if data.get("key") == key else None


def write_cached_oracle(data: Mapping, cache_dir=None) -> Path:
    """Store a search result (atomically: concurrent readers never see a half-written file)."""
    path = _cache_path(data["key"], cache_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(dict(data), indent=1))
    tmp.replace(path)
    return path
