"""The oracle's disk cache: one JSON file per search key, read and written by the driver only.

Directory: the ``cache_dir`` argument, else ``$CHATTER_GYM_ORACLE_CACHE``, else
``runs/oracle_cache/`` in the current directory. Files are written atomically (a temporary file
renamed), so a concurrent reader never sees half a file (docs/scale-out.md: what is cached where).
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

__all__ = ["CACHE_ENV_VAR", "default_cache_dir", "read_cached_oracle", "write_cached_oracle"]

CACHE_ENV_VAR = "CHATTER_GYM_ORACLE_CACHE"


def default_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV_VAR) or Path.cwd() / "runs" / "oracle_cache")


def _cache_path(key: str, cache_dir) -> Path:
    return Path(cache_dir or default_cache_dir()) / f"oracle-{key}.json"


def read_cached_oracle(key: str, cache_dir=None) -> dict | None:
    """The cached search of ``key`` in ``cache_dir`` (default :func:`default_cache_dir`), or None.

    The cache's own writes are atomic, so a bad entry has an outside cause (a partial copy, a full
    disk, a hand edit): it is reported by path (a ``RuntimeWarning``), ignored and recomputed by
    the caller (then replaced), never fatal."""
    path = _cache_path(key, cache_dir)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        data, why = None, f"{e.__class__.__name__}: {e}"
    else:
        why = f"expected a JSON object, got {type(data).__name__}"
    if not isinstance(data, dict):
        warnings.warn(f"oracle cache: ignoring the corrupt entry {path} ({why}); recomputing it", RuntimeWarning,
                      stacklevel=2)
        return None
    return data if data.get("key") == key else None


def write_cached_oracle(data: Mapping, cache_dir=None) -> Path | None:
    """Store a search result (atomically: concurrent readers never see a half-written file); a
    path that cannot be written (a directory in its place, a full disk) is reported, not fatal."""
    path = _cache_path(data["key"], cache_dir)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise IsADirectoryError(f"{path} is a directory")
        tmp.write_text(json.dumps(dict(data), indent=1))
        tmp.replace(path)
    except OSError as e:
        warnings.warn(f"oracle cache: cannot write {path} ({e.__class__.__name__}: {e}); the result is not cached",
                      RuntimeWarning, stacklevel=2)
        return None
    finally:
        tmp.unlink(missing_ok=True)
    return path
