r"""Run a sweep: the tasks missing from the log, on any backend, recorded as each finishes.

:func:`run_sweep` reads ``OUT/results.jsonl`` (:mod:`.store`), submits only the tasks whose key
is not there (one task per point, :func:`~chatter_gym.sweep.tasks.compute_point` on the
:mod:`chatter_gym.execution` backend), and for each result as it arrives (``ray.wait`` order)
appends its line to the log, writes an oracle result into the oracle cache (the driver writes
it; workers share no disk with it), and rewrites the table at most every ``table_every``
seconds and once at the end. Interrupted by Ctrl-C, a killed worker (Ray retries the task) or a
killed driver, the same command continues: finished tasks are never recomputed nor counted twice.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from .store import ResultLog, read_log, write_table
from .tasks import compute_point, oracle_request_of

__all__ = ["run_sweep", "sweep_task"]


def sweep_task(params: dict, compute: tuple, oracle_request=None) -> dict:
    """The task body: the point's results and how long they took (wall seconds)."""
    t0 = time.perf_counter()
    result = compute_point(params, compute, oracle_request)
    return {"result": result, "seconds": time.perf_counter() - t0}


def run_sweep(spec, out_dir: str | Path, *, executor=None, backend: str = "local", n_jobs: int = 1,
              address: str | None = None, limit: int | None = None, progress: bool = False,
              table_every: float = 2.0, oracle_cache=None, task_fn: Callable = sweep_task) -> dict:
    """Compute the missing tasks of ``spec`` into ``out_dir``; returns counts and paths.

    ``limit`` computes at most that many missing tasks (the rest stay missing: a rerun does
    them). ``oracle_cache`` is the oracle cache directory (default: the oracle's default).
    ``task_fn(params, compute, oracle_request)`` replaces the task body (tests inject failures with it).
    Returns ``{"n_tasks", "n_done_before", "n_computed", "n_missing", "seconds", "paths"}``.
    """
    from chatter_gym.execution import make_executor

    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 0):
        raise ValueError(f"limit must be an integer >= 0, got {limit!r}")
    out = Path(out_dir)
    log = ResultLog(out)
    done = read_log(log.path)
    todo = [t for t in spec.tasks if t.key not in done]
    n_before = len(spec.tasks) - len(todo)
    todo = todo[:limit] if limit is not None else todo
    t0 = time.perf_counter()
    bar, ex = None, None
    computed = 0
    try:
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(spec.tasks), initial=n_before, desc=spec.name, unit="task", smoothing=0.05)
        if todo:
            ex = executor or make_executor(backend, n_jobs=n_jobs, address=address)
            last = time.monotonic()
            args = [(dict(t.params), tuple(spec.compute), oracle_request_of(t.params) if "oracle" in spec.compute else None)
                    for t in todo]
            for i, res in ex.imap_unordered(task_fn, args):
                t = todo[i]
                rec = {"key": t.key, "study": t.study, "index": t.index, "params": t.params, **res}
                log.append(rec)
                done.setdefault(t.key, rec)
                computed += 1
                _store_oracle(res["result"], oracle_cache)
                if bar is not None:
                    bar.update()
                if time.monotonic() - last >= table_every:
                    write_table(spec, done, out)
                    last = time.monotonic()
    finally:
        log.close()
        if bar is not None:
            bar.close()
        if ex is not None and executor is None:
            ex.close()
        paths = write_table(spec, read_log(log.path), out)
    return {"n_tasks": len(spec.tasks), "n_done_before": n_before, "n_computed": computed,
            "n_missing": len(spec.tasks) - n_before - computed, "seconds": time.perf_counter() - t0,
            "paths": {k: str(v) for k, v in paths.items()}}


def _store_oracle(result: dict, cache_dir) -> None:
    data = result.get("oracle_record")
    if data is not None and cache_dir is not False:
        from baselines.oracle_cache import write_cached_oracle

        write_cached_oracle(data, cache_dir)
