r"""One execution layer for every parallel command: local processes or a Ray cluster.

``evaluate``, ``compare`` (oracle searches per condition), ``reproduce`` (simulation chunks),
multi-seed ``train`` and ``sweep`` all hand their work to an :class:`Executor` as a list of
*tasks*: a module-level function and its arguments. A task is a pure function of its arguments
(seeds included) and returns its whole result, so

* both backends give bit-identical results (``tests/execution``), and
* nothing a task computes lives only on the machine that ran it: results come back through the
  backend (pickle for processes, Ray's object store for Ray); files (the oracle cache, sweep
  tables, trained models) are written by the driver.

Backends
--------
``"local"`` (default): ``n_jobs == 1`` runs the tasks in this process, in order; ``n_jobs > 1``
runs them in a ``ProcessPoolExecutor`` of ``n_jobs`` spawned processes.

``"ray"``: every task is a Ray remote function call (``num_cpus=1``, ``max_retries``: a task whose
worker process dies is resubmitted by Ray). ``address=None`` starts a private local Ray instance
with ``n_jobs`` CPUs (``ray.init(address="local")``, never someone else's cluster) and stops it at
:meth:`Executor.close`; ``"auto"`` or ``"ray://host:port"`` joins a running cluster, whose size
then sets the parallelism, and ships this code to it (Ray ``runtime_env`` ``py_modules``). An
already initialised Ray (e.g. a test fixture) is used as it is and left running.

Every task in a worker process runs single-threaded (numba and torch set to one thread), so
``n_jobs`` tasks share ``n_jobs`` cores without oversubscription; in-process tasks (``n_jobs == 1``)
keep this process's settings (the kernel's loops are independent rows, so the thread count never
changes a result). Results are yielded as tasks finish
(:meth:`Executor.imap_unordered`, via ``ray.wait``), which is what lets a sweep write each one
down at once; :meth:`Executor.map` returns them in submission order.

The command line's ``--backend``, ``--address`` and ``--n-jobs`` are defined in
:mod:`chatter_gym.cli.options`, which calls :func:`make_executor`.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .validation import check_int

__all__ = ["BACKENDS", "Executor", "LocalExecutor", "RayExecutor", "make_executor", "run_single_threaded"]

BACKENDS = ("local", "ray")
#: Ray resubmits a task this many times when its worker process dies (system failures only:
#: an exception raised by the task itself is a bug or bad input and is raised at once).
DEFAULT_MAX_RETRIES = 3
#: Tasks submitted ahead per worker (enough to keep every worker busy, few to cancel on Ctrl-C).
_IN_FLIGHT_PER_WORKER = 4
#: Object store of a private local Ray instance: results are small (tables, a model of ~1 MB).
_LOCAL_OBJECT_STORE = 256 * 1024 ** 2


def _single_thread() -> None:
    import numba

    numba.set_num_threads(1)
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(1)


def run_single_threaded(fn: Callable, args: tuple) -> Any:
    """``fn(*args)`` with numba (and torch, if installed) on one thread: the body of every task."""
    _single_thread()
    return fn(*args)


class Executor:
    """Runs tasks ``fn(*args)``; see the module docstring. Use as a context manager."""

    backend = ""

    @property
    def n_workers(self) -> int:
        """How many tasks run at once (used to size chunks of work)."""
        raise NotImplementedError

    def imap_unordered(self, fn: Callable, arg_list: Sequence[tuple]) -> Iterator[tuple[int, Any]]:
        """``(index, fn(*arg_list[index]))`` for every task, as each finishes."""
        raise NotImplementedError

    def map(self, fn: Callable, arg_list: Sequence[tuple], on_result: Callable[[int, Any], None] | None = None) -> list:
        """Results in submission order; ``on_result(index, result)`` is called as each finishes."""
        out: list[Any] = [None] * len(arg_list)
        for i, r in self.imap_unordered(fn, arg_list):
            out[i] = r
            if on_result is not None:
                on_result(i, r)
        return out

    def close(self) -> None:
        pass

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _check_spawnable_main() -> None:
    """A spawned worker re-imports the parent's main script by its path; a script read from stdin
    (``python - <<EOF``) has the path ``"<stdin>"``, and every worker would die at start-up (Python
    reports that only as ``BrokenProcessPool``). ``python -c``, notebooks and the REPL have no path
    and are fine."""
    path = getattr(sys.modules.get("__main__"), "__file__", None)
    if path is not None and not os.path.exists(path):
        raise ValueError(f"n_jobs > 1 runs tasks in spawned processes, which re-import the main script, and its "
                         f"path {path!r} is not a file (a script read from stdin?): run it from a file, or use "
                         f"n_jobs=1")


class LocalExecutor(Executor):
    """In this process (``n_jobs == 1``) or a pool of ``n_jobs`` spawned processes (kept for the
    executor's lifetime, so consecutive phases of one command pay the process start-up once)."""

    backend = "local"

    def __init__(self, n_jobs: int = 1):
        self.n_jobs = _check_jobs(n_jobs)
        if self.n_jobs > 1:
            _check_spawnable_main()
        self._pool: cf.ProcessPoolExecutor | None = None

    @property
    def n_workers(self) -> int:
        return self.n_jobs

    def imap_unordered(self, fn, arg_list):
        arg_list = list(arg_list)
        if self.n_jobs == 1 or len(arg_list) <= 1:
            for i, a in enumerate(arg_list):  # in this process: its thread settings are left alone
                yield i, fn(*a)
            return
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.n_jobs, mp_context=mp.get_context("spawn"))
        futs = {self._pool.submit(run_single_threaded, fn, tuple(a)): i for i, a in enumerate(arg_list)}
        try:
            for f in cf.as_completed(futs):
                yield futs[f], f.result()
        finally:
            for f in futs:
                f.cancel()  # Ctrl-C or an error: queued tasks never start

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor(Executor):
    """Tasks as Ray remote functions (module docstring); ``max_retries`` per task."""

    backend = "ray"

    def __init__(self, n_jobs: int | None = None, address: str | None = None,
                 max_retries: int = DEFAULT_MAX_RETRIES):
        try:
            import ray
        except ImportError:
            raise ValueError("backend='ray' needs the ray package: pip install 'chatter-gym[ray]'") from None
        check_int("max_retries", max_retries, 0)
        self._ray, self._owned = ray, False
        if not ray.is_initialized():
            if address is None:
                ray.init(address="local", num_cpus=_check_jobs(n_jobs or 1), include_dashboard=False,
                         object_store_memory=_LOCAL_OBJECT_STORE, log_to_driver=False)
            else:
                ray.init(address=_check_address(address), runtime_env=_ship_code_env(), log_to_driver=False)
            self._owned = True
        self._remote = ray.remote(num_cpus=1, max_retries=max_retries)(run_single_threaded)
        self._n = max(1, int(ray.cluster_resources().get("CPU", 1)))

    @property
    def n_workers(self) -> int:
        return self._n

    def imap_unordered(self, fn, arg_list):
        ray = self._ray
        todo = list(enumerate(arg_list))[::-1]
        refs: dict = {}
        limit = _IN_FLIGHT_PER_WORKER * self._n  # Ray's "limit pending tasks" pattern: memory stays flat
        try:
            while todo or refs:
                while todo and len(refs) < limit:
                    i, a = todo.pop()
                    refs[self._remote.remote(fn, tuple(a))] = i
                done, _ = ray.wait(list(refs), num_returns=1)
                for ref in done:
                    yield refs.pop(ref), ray.get(ref)
        finally:
            for ref in refs:  # Ctrl-C or an error: stop what has not finished
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()
        self._owned = False


def _check_jobs(n_jobs) -> int:
    return check_int("n_jobs", n_jobs, 1)


def _check_address(address: str) -> str:
    if address == "auto" or address.startswith("ray://") or ":" in address:
        return address
    raise ValueError(f"address must be 'auto', 'ray://host:port' or 'host:port', got {address!r}")


def _ship_code_env() -> dict:
    """Ray ``runtime_env`` that uploads this project's packages to a remote cluster, so its
    workers need only the dependencies installed, not a copy of the checkout."""
    import importlib

    mods = []
    for name in ("chatter_gym", "baselines", "agents"):
        try:
            mods.append(importlib.import_module(name))
        except ImportError:
            continue
    return {"py_modules": mods, "env_vars": {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}}


def make_executor(backend: str = "local", *, n_jobs: int = 1, address: str | None = None,
                  max_retries: int = DEFAULT_MAX_RETRIES) -> Executor:
    """The :class:`Executor` of ``backend`` (``"local"`` or ``"ray"``); see the module docstring."""
    if backend == "local":
        if address is not None:
            raise ValueError("address is a Ray option: use it with backend='ray'")
        return LocalExecutor(n_jobs)
    if backend == "ray":
        return RayExecutor(n_jobs, address, max_retries)
    raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
