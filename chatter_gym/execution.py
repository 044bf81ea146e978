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
runs them in a ``ProcessPoolExecutor`` of ``n_jobs`` spawned processes. A worker ends when its
driver dies, however it dies (SIGKILL and SIGTERM included): on Linux the kernel kills it
(``prctl(PR_SET_PDEATHSIG, SIGKILL)``); everywhere, a thread in the worker exits it when its pipe
from the driver closes. With the workers gone, multiprocessing's resource tracker sees its own
pipe close and exits too, so nothing holds the caller's stdout/stderr after the driver is killed.

``"ray"``: every task is a Ray remote function call (``num_cpus=1``, ``max_retries``: a task whose
worker process dies is resubmitted by Ray). ``address=None`` starts a private local Ray instance
with ``n_jobs`` CPUs (``ray.init(address="local")``, never someone else's cluster) and stops it at
:meth:`Executor.close`; ``"auto"`` or ``"ray://host:port"`` joins a running cluster, whose size
then sets the parallelism, and ships this code to it (Ray ``runtime_env`` ``py_modules``). An
already initialised Ray (e.g. a test fixture) is used as it is and left running. A Ray that does
not start, or an address where nothing answers within :data:`CONNECT_TIMEOUT` seconds, raises
:class:`BackendUnavailable`.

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
import socket
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .validation import check_int

__all__ = ["BACKENDS", "BackendUnavailable", "Executor", "check_ray_address", "LocalExecutor", "RayExecutor",
           "make_executor", "run_single_threaded"]

BACKENDS = ("local", "ray")
#: Ray resubmits a task this many times when its worker process dies (system failures only:
#: an exception raised by the task itself is a bug or bad input and is raised at once).
DEFAULT_MAX_RETRIES = 3
#: Tasks submitted ahead per worker (enough to keep every worker busy, few to cancel on Ctrl-C).
_IN_FLIGHT_PER_WORKER = 4
#: Object store of a private local Ray instance: results are small (tables, a model of ~1 MB).
_LOCAL_OBJECT_STORE = 256 * 1024 ** 2
#: Seconds to wait for a TCP connection to a Ray ``address`` before calling it unreachable (Ray
#: itself retries a dead address for minutes).
CONNECT_TIMEOUT = 5.0
#: The port of a ``ray://host`` address given without one (Ray Client's default).
_RAY_CLIENT_PORT = 10001
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


class BackendUnavailable(RuntimeError):
    """The backend could not start (Ray did not come up, or nothing answers at its address).

    Not bad input: the same command may work on a retry, or with ``backend="local"``; the message
    says so.
    """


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


def _set_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; ``False`` where that is unavailable."""
    import ctypes
    import signal

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not glibc/musl Linux
        return False
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    prctl.restype = ctypes.c_int
    return prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0


def _exit_when_closed(lifeline) -> None:
    """Block on the driver's pipe; it reads EOF only when the driver is gone (it never writes)."""
    try:
        lifeline.recv_bytes()
    except (EOFError, OSError):
        pass
    os._exit(1)


class _SpawnedFromMainThread:
    """Pickles as whether the process being spawned is spawned from the main thread.

    The parent-death signal fires when the *thread* that created the worker ends, not the
    process: a pool whose workers were started from a short-lived thread would lose them with
    it. ``ProcessPoolExecutor`` pickles a worker's ``initargs`` in the thread that spawns it, so
    this flag is evaluated there, for each worker.
    """

    def __reduce__(self):
        return bool, (threading.current_thread() is threading.main_thread(),)


def _init_worker(driver_pid: int, lifeline, kernel_watch: bool) -> None:
    """Initializer of every local pool worker: end this process when its driver dies.

    ``kernel_watch`` (Linux, spawned from the driver's main thread): the kernel SIGKILLs this
    process when the driver dies, even while a task holds the GIL in compiled code. The parent
    may have died before that request; then this process's parent is no longer the driver.
    Everywhere, a daemon thread exits the process when ``lifeline`` (the read end of a pipe the
    driver holds open) closes: portable, but it needs the GIL, so a long numba call delays it.
    """
    if kernel_watch and sys.platform.startswith("linux"):
        _set_parent_death_signal()
    if os.getppid() != driver_pid:  # the driver died before the request above (or before we ran)
        os._exit(1)
    threading.Thread(target=_exit_when_closed, args=(lifeline,), name="driver-lifeline", daemon=True).start()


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
        self._lifeline = self._read_end = None  # the workers' pipe (write, read ends): open while the pool lives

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
            self._pool = self._start_pool()
        futs = {self._pool.submit(run_single_threaded, fn, tuple(a)): i for i, a in enumerate(arg_list)}
        try:
            for f in cf.as_completed(futs):
                yield futs[f], f.result()
        finally:
            for f in futs:
                f.cancel()  # Ctrl-C or an error: queued tasks never start

    def _start_pool(self) -> cf.ProcessPoolExecutor:
        ctx = mp.get_context("spawn")
        read_end, self._lifeline = ctx.Pipe(duplex=False)
        # each worker gets its own copy of read_end when it is spawned (which may happen at a later
        # submit), so this process keeps it open as long as the pool, and never reads it
        self._read_end = read_end
        return cf.ProcessPoolExecutor(self.n_jobs, mp_context=ctx, initializer=_init_worker,
                                      initargs=(os.getpid(), read_end, _SpawnedFromMainThread()))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._lifeline is not None:  # after the shutdown: the workers have exited normally
            self._lifeline.close()
            self._read_end.close()
            self._lifeline = None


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
                kwargs = dict(address="local", num_cpus=_check_jobs(n_jobs or 1), include_dashboard=False,
                              object_store_memory=_LOCAL_OBJECT_STORE)
            else:
                address = _check_address(address)
                _check_reachable(address)
                kwargs = dict(address=address, runtime_env=_ship_code_env())
            _start_ray(ray, **kwargs)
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


def check_ray_address(address: str, *, reachable: bool = True, timeout: float | None = None) -> str:
    """``address`` if it is well formed and (``reachable``) something answers there.

    Raises ``ValueError`` for a malformed address and :class:`BackendUnavailable` for one where
    nothing listens, within ``timeout`` seconds (default :data:`CONNECT_TIMEOUT`).

    >>> check_ray_address("auto")
    'auto'
    >>> check_ray_address("bogus")
    Traceback (most recent call last):
    ...
    ValueError: address must be 'auto', 'ray://host:port' or 'host:port', got 'bogus'
    """
    address = _check_address(address)
    if reachable:
        _check_reachable(address, timeout)
    return address


def _unavailable(reason: str) -> BackendUnavailable:
    return BackendUnavailable(f"Ray did not start ({reason}): retry, or use --backend local")


def _start_ray(ray, **kwargs) -> None:
    """``ray.init(**kwargs)``, its failures as one :class:`BackendUnavailable`.

    Ray reports a failed start with bare ``Exception`` s (e.g. "The current node timed out during
    startup" on a loaded machine), ``ConnectionError`` or ``RuntimeError``: none is bad input of
    ours, so every ``Exception`` is caught; Ctrl-C (``KeyboardInterrupt``) is not.
    """
    try:
        ray.init(log_to_driver=False, **kwargs)
    except Exception as e:
        lines = [line.strip() for line in str(e).splitlines() if line.strip()]
        reason = lines[0] if lines else type(e).__name__
        if len(reason) > 600:  # Ray's token message (what to copy where) is ~450 characters: kept whole
            reason = reason[:597] + "..."
        try:  # stop whatever part of a local instance did start
            ray.shutdown()
        except Exception:
            pass
        raise _unavailable(reason) from e


def _host_port(address: str) -> tuple[str, int] | None:
    """The TCP endpoint of a Ray ``address`` (``None`` for ``"auto"``, which Ray resolves itself)."""
    if address == "auto":
        return None
    rest = address[len("ray://"):] if address.startswith("ray://") else address
    rest = rest.split("/", 1)[0]
    host, sep, port = rest.rpartition(":")
    if not sep or "]" in port:  # "ray://host" or "ray://[::1]": no port given
        host, port = rest, str(_RAY_CLIENT_PORT)
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"address must be 'auto', 'ray://host[:port]' or 'host:port' with a port in 1..65535, "
                         f"got {address!r}")
    return host, int(port)


def _check_reachable(address: str, timeout: float | None = None) -> None:
    """Raise :class:`BackendUnavailable` unless something accepts a TCP connection at ``address``
    within ``timeout`` seconds (default :data:`CONNECT_TIMEOUT`). Ray's own connect retries a
    dead address for minutes; this bounds the common case of a wrong or stopped cluster.

    >>> _check_reachable("auto")  # resolved by Ray: not checked here
    >>> _check_reachable("127.0.0.1:1", timeout=1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    chatter_gym.execution.BackendUnavailable: Ray did not start (nothing answers at 127.0.0.1:1: ...
    """
    endpoint = _host_port(address)
    if endpoint is None:
        return
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    try:
        with socket.create_connection(endpoint, timeout=timeout):
            pass
    except OSError as e:  # refused, timed out, unknown host, no route
        why = f"no answer within {timeout:g} s" if isinstance(e, TimeoutError) else (e.strerror or str(e))
        raise _unavailable(f"nothing answers at {endpoint[0]}:{endpoint[1]}: {why}") from e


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
