"""Validated reading of the project's stores: one reader for every file the project reads back.

The oracle cache (``baselines.oracle_cache``), the sweep's log (``chatter_gym.sweep.store``), run
directories and checkpoints (``agents.rundir``) are files the project wrote earlier and reads
back. Their writes are atomic, so a bad entry has an outside cause: a partial copy, a full disk,
a hand edit, another version of the code. Such an entry must never break every later run: the
readers here report it as ONE ``RuntimeWarning`` naming the file (and the line of a JSONL log)
and what is wrong, and return None (or skip the line), so that the caller recomputes the entry
and writes it again.

A :class:`Schema` says what a good record is: field name -> :class:`Field` (the expected kind,
strictly: a bool is not an integer, a number is finite unless allowed otherwise, ``"1"`` is not a
number), plus an optional check across fields.

>>> import json, tempfile, warnings
>>> from pathlib import Path
>>> schema = Schema("demo store", {"key": Field(str), "n": Field(int), "x": Field(float, nullable=True)})
>>> schema.problem({"key": "a", "n": True, "x": None})
"field 'n' must be an integer, got True"
>>> path = Path(tempfile.mkdtemp()) / "entry.json"
>>> _ = path.write_text(json.dumps({"key": "a", "n": 3, "x": 0.5}))
>>> read_json_record(path, schema, key="a")
{'key': 'a', 'n': 3, 'x': 0.5}
>>> _ = path.write_text(json.dumps({"key": "a", "n": 3, "x": "abc"}))
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     read_json_record(path, schema, key="a") is None
True
>>> print(str(caught[0].message).replace(str(path), "PATH"))
demo store: ignoring the corrupt entry PATH (field 'x' must be a finite number or null, got 'abc'); recomputing it
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

__all__ = ["Field", "Schema", "RecordError", "JsonlScan", "warn_bad_entry", "read_record", "read_json_record",
           "scan_jsonl", "check_file_path"]

#: The kinds a field may have, as their names appear in messages.
_KIND_NAMES = {str: "a string", int: "an integer", float: "a finite number", bool: "a boolean", dict: "an object",
               list: "a list"}


class RecordError(ValueError):
    """A record that does not match its :class:`Schema` (raised by :meth:`Schema.validate`)."""


def _show(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


@dataclass(frozen=True)
class Field:
    """What one field of a record must be.

    Parameters
    ----------
    kind : type or tuple of types
        ``str``, ``int``, ``float``, ``bool``, ``dict`` or ``list`` (JSON's kinds), or a tuple of
        them. Strict: a bool is not an ``int`` or ``float``; ``float`` accepts an integer (JSON
        writes ``1.0`` as ``1.0`` but a hand edit may say ``1``).
    required : bool
        A missing field is a bad record (else it may be absent; if present it is checked).
    nullable : bool
        ``None`` (JSON ``null``) is allowed.
    finite : bool
        Numbers must be finite (NaN and infinities are refused): the default.
    choices : tuple
        If not empty, the allowed values.
    items : Field, optional
        What each element of a list, or each value of an object, must be.
    fields : Schema, optional
        The fields of a nested object.
    length : int, optional
        The exact length of a list.
    check : callable, optional
        ``check(value) -> str | None``: a reason the value is bad, or None; called last.
    """

    kind: type | tuple[type, ...]
    required: bool = True
    nullable: bool = False
    finite: bool = True
    choices: tuple = ()
    items: Field | None = None
    fields: Schema | None = None
    length: int | None = None
    check: Callable[[Any], str | None] | None = None

    def __post_init__(self) -> None:
        kinds = self.kind if isinstance(self.kind, tuple) else (self.kind,)
        bad = [k for k in kinds if k not in _KIND_NAMES]
        if not kinds or bad:
            raise ValueError(f"Field kind must be among str, int, float, bool, dict, list; got {self.kind!r}")

    @property
    def kinds(self) -> tuple[type, ...]:
        return self.kind if isinstance(self.kind, tuple) else (self.kind,)

    def _expected(self) -> str:
        names = [_KIND_NAMES[k] if self.finite or k is not float else "a number" for k in self.kinds]
        return " or ".join(names + (["null"] if self.nullable else []))

    def _kind_ok(self, value: Any) -> bool:
        for k in self.kinds:
            if k is bool and isinstance(value, bool):
                return True
            if k in (int, float) and isinstance(value, bool):
                continue  # True is an int to Python, not to a record
            if k is float and isinstance(value, (int, float)):
                return not (self.finite and isinstance(value, float) and not math.isfinite(value))
            if k is not float and isinstance(value, k):
                return True
        return False

    def problem(self, value: Any, name: str) -> str | None:
        """Why ``value`` (the field ``name``: its path, ``a``, ``a.b``, ``a[0]``) is bad, or None."""
        if value is None:
            return None if self.nullable else f"field {name!r} must be {self._expected()}, got None"
        if not self._kind_ok(value):
            return f"field {name!r} must be {self._expected()}, got {_show(value)}"
        if self.choices and value not in self.choices:
            return f"field {name!r} must be one of {list(self.choices)}, got {_show(value)}"
        if self.length is not None and isinstance(value, list) and len(value) != self.length:
            return f"field {name!r} must have {self.length} elements, got {len(value)}"
        if self.items is not None and isinstance(value, (list, dict)):
            pairs = enumerate(value) if isinstance(value, list) else value.items()
            for i, v in pairs:
                why = self.items.problem(v, f"{name}[{i}]")
                if why:
                    return why
        if self.fields is not None and isinstance(value, dict):
            why = self.fields.problem(value, prefix=f"{name}.")
            if why:
                return why
        return self.check(value) if self.check is not None else None


@dataclass(frozen=True)
class Schema:
    """What a good record of one store is.

    Parameters
    ----------
    store : str
        The store's name, first in every warning ("oracle cache", "sweep log").
    fields : mapping of str to Field
        The record's fields; unknown fields are allowed (a newer writer may add some).
    check : callable, optional
        ``check(record) -> str | None``: a reason across fields (after every field passed), or None.
    remedy : str
        What the caller does with a bad entry, said at the end of the warning.

    >>> s = Schema("s", {"a": Field(list, items=Field(float), length=2)})
    >>> s.problem({"a": [1.0, float("nan")]})
    "field 'a[1]' must be a finite number, got nan"
    >>> s.problem([1, 2])
    'expected a JSON object, got list'
    """

    store: str
    fields: Mapping[str, Field]
    check: Callable[[dict], str | None] | None = None
    remedy: str = "recomputing it"

    def __post_init__(self) -> None:
        object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))  # a frozen schema stays frozen
        bad = [k for k, f in self.fields.items() if not isinstance(k, str) or not isinstance(f, Field)]
        if bad:
            raise ValueError(f"Schema fields must map names (str) to Field, bad entries: {bad!r}")

    def problem(self, record: Any, *, prefix: str = "") -> str | None:
        """Why ``record`` is not a good record, or None."""
        if not isinstance(record, dict):
            return f"expected a JSON object, got {type(record).__name__}"
        for name, f in self.fields.items():
            if name not in record:
                if f.required:
                    return f"field {prefix + name!r} is missing"
                continue
            why = f.problem(record[name], prefix + name)
            if why:
                return why
        return self.check(record) if self.check is not None else None

    def validate(self, record: Any, what: str = "record") -> dict:
        """``record`` if it is good, else :class:`RecordError` naming ``what`` and the reason
        (for writers: a store never writes what its reader would refuse)."""
        why = self.problem(record)
        if why:
            raise RecordError(f"{self.store}: bad {what} ({why})")
        return record


def warn_bad_entry(store: str, path: str | Path, why: str, *, line: int | None = None,
                   remedy: str = "recomputing it", stacklevel: int = 2) -> None:
    """The one warning of a bad entry: ``STORE: ignoring the corrupt entry PATH[, line N] (WHY); REMEDY``.

    ``stacklevel`` is ``warnings.warn``'s, counted from the function calling this one (1: that
    function's line, 2: its caller's)."""
    where = f"{path}" if line is None else f"{path}, line {line}"
    warnings.warn(f"{store}: ignoring the corrupt entry {where} ({why}); {remedy}", RuntimeWarning,
                  stacklevel=stacklevel + 1)


def _reason(e: BaseException) -> str:
    return f"{e.__class__.__name__}: {e}"


def read_record(path: str | Path, parse: Callable[[bytes], Any], schema: Schema | None = None, *,
                store: str | None = None, remedy: str | None = None, key: Any = None, key_field: str = "key",
                stacklevel: int = 2) -> Any:
    """``parse(bytes of path)`` checked against ``schema``, or None: absent (silently) or bad (one warning).

    Bad: a directory (or anything but a regular file) at ``path``, unreadable, ``parse`` raising
    anything (a loader's error class is the reason shown: json, yaml, zip, torch all differ), the
    schema refusing the value, or ``value[key_field] != key`` when ``key`` is given. ``store`` and
    ``remedy`` start and end the warning (default: the schema's, else "store" and "recomputing it").

    >>> read_record("/nonexistent/entry.json", json.loads) is None
    True
    """
    path = Path(path)
    store = store or (schema.store if schema is not None else "store")
    remedy = remedy or (schema.remedy if schema is not None else "recomputing it")
    if not os.path.lexists(path):
        return None
    try:
        if not path.is_file():
            raise IsADirectoryError(f"{path} is a directory" if path.is_dir() else f"{path} is not a regular file")
        value = parse(path.read_bytes())
    except Exception as e:  # noqa: BLE001 - any failure to read back our own file is a bad entry, shown by class
        why = _reason(e)
    else:
        why = schema.problem(value) if schema is not None else None
        if why is None and key is not None:
            got = value.get(key_field) if isinstance(value, dict) else None
            why = None if got == key else f"field {key_field!r} is {_show(got)}, expected {key!r}"
        if why is None:
            return value
    warn_bad_entry(store, path, why, remedy=remedy, stacklevel=stacklevel)
    return None


def read_json_record(path: str | Path, schema: Schema, *, key: Any = None, key_field: str = "key",
                     stacklevel: int = 2) -> dict | None:
    """The JSON object in ``path`` if it matches ``schema`` (and ``key``), else None (see :func:`read_record`)."""
    return read_record(path, json.loads, schema, key=key, key_field=key_field, stacklevel=stacklevel + 1)


@dataclass
class JsonlScan:
    """A JSONL log as read: the good records, and whether the file needs rewriting.

    ``records``: the good records in file order; ``lines``: their raw lines (bytes, newline kept),
    so a rewrite keeps them byte for byte; ``n_bad``: bad complete lines; ``torn``: the last line
    had no newline (a write cut short)."""

    records: list[dict]
    lines: list[bytes]
    n_bad: int = 0
    torn: bool = False

    @property
    def clean(self) -> bool:
        return not self.n_bad and not self.torn


def scan_jsonl(path: str | Path, schema: Schema, *, stacklevel: int = 2) -> JsonlScan:
    """Read a JSON-lines log, one warning per bad line (naming the file and line), skipping it.

    Bad lines: not JSON, not UTF-8, a blank line, a value the schema refuses, and a last line
    without its newline (a writer killed mid-line). A missing file is an empty log; a directory
    (or an unreadable file) in its place is one warning and an empty log (the caller decides
    whether it can rebuild: see :func:`check_file_path`).

    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "log.jsonl"
    >>> _ = p.write_text('{"key": "a"}\\n{"key": 1}\\n')
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     scan = scan_jsonl(p, Schema("log", {"key": Field(str)}))
    >>> scan.records, scan.n_bad, "line 2" in str(caught[0].message)
    ([{'key': 'a'}], 1, True)
    """
    path = Path(path)
    scan = JsonlScan([], [])
    if not os.path.lexists(path):
        return scan
    try:
        if not path.is_file():
            raise IsADirectoryError(f"{path} is a directory" if path.is_dir() else f"{path} is not a regular file")
        data = path.read_bytes()
    except OSError as e:
        warn_bad_entry(schema.store, path, _reason(e), remedy=schema.remedy, stacklevel=stacklevel)
        return scan
    # split on b"\n" only (as the writers end lines), so a stray b"\r" stays inside its line
    lines = [part + b"\n" for part in data.split(b"\n")]
    lines[-1] = lines[-1][:-1]  # what follows the last newline: b"" for a whole file, else a torn line
    for number, line in enumerate(lines if lines[-1] else lines[:-1], start=1):
        if not line.endswith(b"\n"):
            scan.torn = True
            warn_bad_entry(schema.store, path, "the last line has no end: a write was cut short", line=number,
                           remedy=schema.remedy, stacklevel=stacklevel)
            break
        try:
            rec = json.loads(line)
        except ValueError as e:  # json's errors and UnicodeDecodeError
            why = _reason(e)
        else:
            why = schema.problem(rec)
        if why:
            scan.n_bad += 1
            warn_bad_entry(schema.store, path, why, line=number, remedy=schema.remedy, stacklevel=stacklevel)
            continue
        scan.records.append(rec)
        scan.lines.append(line)
    return scan


def check_file_path(path: str | Path, what: str) -> Path:
    """``path`` if a file can be written there, else ``ValueError`` naming it (``what``: its role).

    For a store's own files: a directory (or other non-file) in place of one is not ours to delete,
    so it is an error found before any work, not a traceback after it.

    >>> import tempfile
    >>> check_file_path(tempfile.gettempdir(), "the sweep's log")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: the sweep's log ... is a directory, not a file; move it away (or choose another output directory)
    """
    path = Path(path)
    if os.path.lexists(path) and not path.is_file():
        kind = "a directory" if path.is_dir() else "not a regular file"
        raise ValueError(f"{what} {path} is {kind}, not a file; move it away (or choose another output directory)")
    return path
