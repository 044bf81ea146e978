"""The oracle's disk cache: one JSON file per search key, read and written by the driver only.

Directory: the ``cache_dir`` argument, else ``$CHATTER_GYM_ORACLE_CACHE``, else
``runs/oracle_cache/`` in the current directory. Files are written atomically (a temporary file
renamed), so a concurrent reader never sees half a file (docs/scale-out.md: what is cached where).

Every entry is read through :func:`chatter_gym.records.read_json_record` against
:data:`ORACLE_SCHEMA`: a file that is not a complete, well-typed entry of its key (a partial copy,
a hand edit, a directory in its place) is one ``RuntimeWarning`` naming it, then recomputed and
replaced by the caller; the writer refuses what the reader would refuse.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

from chatter_gym.records import Field, Schema, read_json_record

__all__ = ["CACHE_ENV_VAR", "default_cache_dir", "read_cached_oracle", "write_cached_oracle"]

CACHE_ENV_VAR = "CHATTER_GYM_ORACLE_CACHE"


def _families_agree(entry: dict) -> str | None:
    """The chosen family's coefficients are numbers, the other family's null, the action its length."""
    sta = entry["controller"] == "sta"
    need, null = (("c1", "c2"), ("m",)) if sta else (("m",), ("c1", "c2"))
    for name in need:
        if entry[name] is None:
            return f"field {name!r} must be a finite number for controller {entry['controller']!r}, got None"
    for name in null:
        if entry[name] is not None:
            return f"field {name!r} must be null for controller {entry['controller']!r}, got {entry[name]!r}"
    n = 2 if sta else 1
    if len(entry["action"]) != n:
        return f"field 'action' must have {n} elements for controller {entry['controller']!r}, got {len(entry['action'])}"
    return None


_COUNT, _NUMBER = Field(int), Field(float)
_BUDGET = Schema("oracle budget", {k: _COUNT for k in ("grid", "fosmc_grid", "maxfev", "fosmc_maxfev", "finalists")})

#: One cache entry: the request it answers (the payload of ``baselines.oracle.oracle_request``,
#: hashed into ``key``) and the search's result (``baselines.oracle.compute_oracle``).
#: (Not in ``__all__``: a Schema instance, whose ``__module__`` is chatter_gym.records.)
ORACLE_SCHEMA = Schema("oracle cache", {
    "key": Field(str), "version": _COUNT, "physics": Field(str), "condition": Field(dict, items=_NUMBER),
    "env_kwargs": Field(dict), "seed": _COUNT, "n_episodes": _COUNT, "budget": Field(dict, fields=_BUDGET),
    "protocol": Field(str), "controller": Field(str, choices=("sta", "fosmc")),
    "action": Field(list, items=_NUMBER), "reward": _NUMBER, "c1": Field(float, nullable=True),
    "c2": Field(float, nullable=True), "m": Field(float, nullable=True),
    "baseline_rewards": Field(dict, items=_NUMBER), "n_evaluations": _COUNT, "seconds": _NUMBER,
}, check=_families_agree)


def default_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV_VAR) or Path.cwd() / "runs" / "oracle_cache")


def _cache_path(key: str, cache_dir) -> Path:
    return Path(cache_dir or default_cache_dir()) / f"oracle-{key}.json"


def read_cached_oracle(key: str, cache_dir=None) -> dict | None:
    """The cached search of ``key`` in ``cache_dir`` (default :func:`default_cache_dir`), or None.

    The cache's own writes are atomic, so a bad entry has an outside cause (a partial copy, a full
    disk, a hand edit): it is reported by path (a ``RuntimeWarning``), ignored and recomputed by
    the caller (then replaced), never fatal. Bad: not JSON, not an object, another ``key``, a
    field of :data:`ORACLE_SCHEMA` missing or of the wrong kind, a NaN where a number must be finite."""
    return read_json_record(_cache_path(key, cache_dir), ORACLE_SCHEMA, key=key, stacklevel=2)


def write_cached_oracle(data: Mapping, cache_dir=None) -> Path | None:
    """Store a search result (atomically: concurrent readers never see a half-written file); a
    path that cannot be written (a directory in its place, a full disk) is reported, not fatal.

    An entry :data:`ORACLE_SCHEMA` refuses is a ``ValueError`` (a bug of the writer's caller: the
    cache never stores what its reader would throw away)."""
    ORACLE_SCHEMA.validate(data, "entry to write")
    path = _cache_path(data["key"], cache_dir)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise IsADirectoryError(f"{path} is a directory")
        tmp.write_text(json.dumps(dict(data), indent=1, allow_nan=False))
        tmp.replace(path)
    except OSError as e:
        warnings.warn(f"oracle cache: cannot write {path} ({e.__class__.__name__}: {e}); the result is not cached",
                      RuntimeWarning, stacklevel=2)
        return None
    finally:
        tmp.unlink(missing_ok=True)
    return path
