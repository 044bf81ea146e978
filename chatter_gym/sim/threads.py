r"""Which kernel runs a :class:`~chatter_gym.sim.LoopBatch` call: one thread (the default), or the
thread pool when the caller asks for it, with the loops spread over the threads in parts of about
equal cost.

The rule is static, so the same call always takes the same path:

* **One thread unless asked.** A call may use more threads only if the caller asked for them:
  :func:`set_threads` (or :func:`use_threads` for a block of code; ``threads=`` of
  :func:`run_kernel` for one call), or ``NUMBA_NUM_THREADS`` set in the environment by the user.
  Without either, every call runs on one thread.
* **The pool only where it can run:** two loops or more, at least ``min_steps`` steps in the call,
  and numba's thread count above one (``numba.set_num_threads(1)``, which every task of
  :mod:`chatter_gym.execution` sets, keeps one thread). The threads used are the fewer of those
  asked for and numba's count. A process forked from one that ran the pool keeps to one thread
  (GNU OpenMP is not fork-safe).

One thread is the default because the pool pays only on free cores: a pool thread that shares
its core with another process makes the whole call wait for it, and only the caller knows how
busy the machine is.

The parts change only which thread runs a loop, never its arithmetic: both kernels give the same
results, bit for bit. The loops of one call differ in cost by up to 100x (an env decision is 512
steps at small :math:`\mu\Omega` and tens of thousands at large, where the step resolves the
disturbance), so equal *counts* per thread (``prange``'s own split) would often leave one thread
idle; :func:`balanced_parts` balances the estimated costs instead.

>>> import numpy as np
>>> from chatter_gym.sim import threads
>>> with threads.use_threads(2):
...     threads.requested_threads()
2
>>> threads.parallel_parts(np.array([9000, 9000]), np.array([True, True]), 4000, threads=1) is None
True
>>> threads.balanced_parts(np.array([5.0, 1.0, 4.0]), 2)
(array([0, 2, 1]), array([0, 1, 3]))
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Iterator
from contextlib import contextmanager

import numba
import numpy as np

from ..validation import check_int

__all__ = ["run_kernel", "parallel_parts", "loop_costs", "balanced_parts", "requested_threads", "set_threads",
           "use_threads", "FIXED_COST_POWER_TERM", "FIXED_COST_RELAY"]

#: Fixed cost of one loop's call in plain-step equivalents, with and without the |sigma|^rho term:
#: the switching events of one env decision (~32; an event of the super-twisting costs ~70 plain
#: steps, one of the relay ~30: the PPO setting of ``benchmarks/bench_env.py``, timed per loop).
FIXED_COST_POWER_TERM, FIXED_COST_RELAY = 2000.0, 800.0
#: ``threads``: the count asked for by :func:`set_threads` (None: the environment's rule);
#: ``pool_pid``: the process that last ran the pool.
_state: dict = {"threads": None, "pool_pid": None}


def requested_threads() -> int:
    """The threads a call may use: :func:`set_threads`'s count, else ``NUMBA_NUM_THREADS`` if the
    user set it (an integer), else 1."""
    if _state["threads"] is not None:
        return _state["threads"]
    try:
        return max(1, int(os.environ.get("NUMBA_NUM_THREADS", "1")))
    except ValueError:  # numba itself refuses such a value at import
        return 1


def set_threads(threads: int | None) -> None:
    """Let every later call use up to ``threads`` threads (an integer >= 1; 1: one thread), or
    return to the default rule with None (see the module docstring).

    Raises
    ------
    ValueError
        If ``threads`` is not None and not an integer >= 1.
    """
    _state["threads"] = None if threads is None else check_int("threads", threads, 1)


@contextmanager
def use_threads(threads: int | None) -> Iterator[None]:
    """:func:`set_threads` for the calls inside a ``with`` block, then the previous setting again."""
    old = _state["threads"]
    set_threads(threads)
    try:
        yield
    finally:
        _state["threads"] = old


def loop_costs(nsteps: np.ndarray, has_power_term: np.ndarray) -> np.ndarray:
    r"""Estimated cost of each loop's call (plain-step units): its steps plus the fixed cost of
    its events (larger for controllers with the :math:`|\sigma|^\rho` term, ``has_power_term``)."""
    nsteps = np.asarray(nsteps, dtype=float)
    fixed = np.where(np.asarray(has_power_term, bool), FIXED_COST_POWER_TERM, FIXED_COST_RELAY)
    return nsteps + np.where(nsteps > 0, fixed, 0.0)


def balanced_parts(cost: np.ndarray, parts: int) -> tuple[np.ndarray, np.ndarray]:
    """``(order, starts)``: loops ``order[starts[p]:starts[p + 1]]`` form part ``p``, ``parts``
    parts of about equal total cost (longest first onto the least loaded part, the LPT rule:
    within 4/3 of the best split). ``order`` is a permutation of ``range(len(cost))``."""
    cost = np.asarray(cost, dtype=float)
    parts = max(1, min(int(parts), cost.size))
    members: list[list[int]] = [[] for _ in range(parts)]
    heap = [(0.0, p) for p in range(parts)]
    for i in np.argsort(-cost, kind="stable").tolist():
        load, p = heapq.heappop(heap)
        members[p].append(i)
        heapq.heappush(heap, (load + float(cost[i]), p))
    order = np.fromiter((i for m in members for i in m), dtype=np.int64, count=cost.size)
    starts = np.zeros(parts + 1, dtype=np.int64)
    np.cumsum([len(m) for m in members], out=starts[1:])
    return order, starts


def parallel_parts(nsteps: np.ndarray, has_power_term: np.ndarray, min_steps: int, threads: int | None = None):
    """The parts ``(order, starts)`` of a call on the thread pool, one per thread, or ``None`` where
    the call runs on one thread (see the module docstring). ``threads``: asked for this call
    (None: :func:`requested_threads`)."""
    n = requested_threads() if threads is None else check_int("threads", threads, 1)
    n = min(n, numba.get_num_threads())
    if n < 2 or nsteps.size < 2 or int(nsteps.sum()) < min_steps:
        return None
    # GNU OpenMP (numba's pool here) is not fork-safe: a process forked from one that ran the pool
    # keeps to one thread (SB3's subprocess envs and chatter_gym.execution use spawn/forkserver)
    if _state["pool_pid"] not in (None, os.getpid()):
        return None
    return balanced_parts(loop_costs(nsteps, has_power_term), n)


def run_kernel(serial, pool, args: tuple, nsteps: np.ndarray, has_power_term: np.ndarray, min_steps: int,
               threads: int | None = None) -> None:
    """``serial(*args)``, or ``pool(*args, order, starts)`` where :func:`parallel_parts` gives parts."""
    parts = parallel_parts(nsteps, has_power_term, min_steps, threads)
    if parts is None:
        serial(*args)
        return
    _state["pool_pid"] = os.getpid()
    pool(*args, *parts)
