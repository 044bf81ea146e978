r"""Where a sweep's results live: an append-only log, rebuilt into a table.

``OUT/results.jsonl`` holds one line per finished task, ``{"key", "study", "index", "params",
"result", "seconds"}``, appended with a single ``write`` on an ``O_APPEND`` descriptor and
flushed to disk (``fsync``) before the next task is recorded. A driver killed in the middle of a
line leaves at most one truncated last line, which :func:`read_log` ignores (so that task is
simply computed again); a key that occurs twice (two drivers on one directory) counts once, the
first line winning. Nothing else is state: the table is a function of the spec and the log.

Every line is read through :func:`chatter_gym.records.scan_jsonl` against :data:`LOG_SCHEMA`: a
line that is not a record of a finished task (not JSON, ``"result": 5``, ``"key": [1]``, a torn
last line) is one ``RuntimeWarning`` naming the file and line, and is skipped, so that task is
computed again; :class:`ResultLog` rewrites the log without such lines (atomically) before it
appends. A directory in place of the log or the table is a ``ValueError`` naming it, before any
task runs (it is not ours to delete).

``OUT/results.csv`` and ``OUT/results.json`` (the table: one row per finished task of the spec,
in the spec's order, columns = study, key, the point's parameters, then results) are rewritten
atomically (temporary file + rename) from the log.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

from ..records import Field, Schema, check_file_path, scan_jsonl
from ..validation import jsonable

__all__ = ["ResultLog", "read_log", "table_rows", "write_table"]

LOG_NAME, CSV_NAME, JSON_NAME = "results.jsonl", "results.csv", "results.json"

#: One line of the log: ``key`` and ``result`` are what the table needs; the rest, if present,
#: must be what :func:`~chatter_gym.sweep.runner.run_sweep` writes. (Not in ``__all__``: a
#: Schema instance, whose ``__module__`` is chatter_gym.records.)
LOG_SCHEMA = Schema("sweep log", {
    "key": Field(str), "result": Field(dict), "study": Field(str, required=False),
    "index": Field(int, required=False), "params": Field(dict, required=False),
    "seconds": Field(float, required=False),
}, remedy="that task is computed again")


def read_log(path: str | Path) -> dict[str, dict]:
    """Finished tasks by key (first occurrence wins; a bad or truncated line: a warning naming the
    file and line, then skipped, so its task counts as not finished)."""
    out: dict[str, dict] = {}
    for rec in scan_jsonl(path, LOG_SCHEMA, stacklevel=2).records:
        out.setdefault(rec["key"], rec)
    return out


class ResultLog:
    """Appends task records to ``results.jsonl`` (one atomic line each)."""

    def __init__(self, out_dir: str | Path):
        self.dir = Path(out_dir)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:  # a file in its place or on its path, no permission
            raise ValueError(f"sweep output directory {self.dir}: cannot create it ({e.__class__.__name__}: {e})") from e
        self.path = self.dir / LOG_NAME
        for name, what in ((LOG_NAME, "the sweep's log"), (CSV_NAME, "the sweep's table"),
                           (JSON_NAME, "the sweep's table")):
            check_file_path(self.dir / name, what)
        self._fd = None
        self._repair()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def _repair(self) -> None:
        """Rewrite the log without its bad lines (a torn last line of a driver killed mid-write, a
        hand edit), so that new lines start clean and each bad line is reported once, not on every run.

        Atomic (temporary file + rename). A second driver appending to the same log at that moment
        would append to the replaced file: its lines are lost and its tasks simply computed again."""
        scan = scan_jsonl(self.path, LOG_SCHEMA, stacklevel=4)
        if not scan.clean:
            _atomic_write_bytes(self.path, b"".join(scan.lines))

    def append(self, record: Mapping) -> None:
        line = (json.dumps(jsonable(record), allow_nan=False, sort_keys=True) + "\n").encode()
        os.write(self._fd, line)
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> ResultLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def table_rows(spec, done: Mapping[str, dict]) -> list[dict]:
    """One flat row per finished task of ``spec``, in spec order (``oracle_record`` left out)."""
    rows = []
    for t in spec.tasks:
        rec = done.get(t.key)
        if rec is None:
            continue
        res = {k: v for k, v in rec["result"].items() if k != "oracle_record"}
        rows.append(jsonable({"study": t.study, "index": t.index, "key": t.key, **t.params, **res}))
    return rows


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def _atomic_write(path: Path, text: str) -> None:
    check_file_path(path, "the sweep's table")  # a directory there: an error naming it, not IsADirectoryError
    _atomic_write_bytes(path, text.encode("utf-8"))


def _csv_text(rows: Iterable[Mapping], columns: list[str]) -> str:
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else (json.dumps(r[k]) if isinstance(r[k], (list, dict)) else r[k])
                    for k in columns})
    return buf.getvalue()


#: Result columns in reading order (after the point's parameters); unknown ones follow, sorted.
_RESULT_ORDER = ("delta", "Delta", "Omega_value", "k1", "k2", "M", "err_amplitude", "err_frequency", "err_power",
                 "hb_amplitude", "hb_frequency", "hb_power", "hb_stable", "hb_solutions", "sim_amplitude",
                 "sim_frequency", "sim_power", "sim_oscillating", "sim_steady", "sim_diverged", "sim_dt",
                 "sim_window_min", "oracle_controller", "oracle_reward", "oracle_c1", "oracle_c2", "oracle_m")


def _columns(spec, rows) -> list[str]:
    cols = ["study", "index", "key"]
    for t in spec.tasks:
        cols += [k for k in t.params if k not in cols]
    present = {k for r in rows for k in r}
    cols = [c for c in cols if c in present or c in ("study", "index", "key")]
    cols += [c for c in _RESULT_ORDER if c in present and c not in cols]
    return cols + sorted(present - set(cols))


def write_table(spec, done: Mapping[str, dict], out_dir: str | Path) -> dict[str, Path]:
    """Rewrite ``results.csv`` and ``results.json`` from the finished tasks (atomically)."""
    out = Path(out_dir)
    rows = table_rows(spec, done)
    columns = _columns(spec, rows)
    paths = {"csv": out / CSV_NAME, "json": out / JSON_NAME}
    _atomic_write(paths["csv"], _csv_text(rows, columns))
    meta = {"name": spec.name, "compute": list(spec.compute), "n_tasks": len(spec.tasks), "n_done": len(rows),
            "axes": spec.axes}
    body = ",\n".join(json.dumps(r, allow_nan=False) for r in rows)  # one row per line: small, diffable
    head = json.dumps({**meta, "columns": columns}, allow_nan=False)[:-1]
    _atomic_write(paths["json"], f'{head}, "rows": [\n{body}\n]}}\n')
    return paths
