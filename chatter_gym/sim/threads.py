r"""Which kernel runs a :class:`~chatter_gym.sim.LoopBatch` call: one thread, or the thread pool
with the loops spread over the threads in parts of about equal cost.

The parts change only which thread runs a loop, never its arithmetic: both kernels give the same
results, bit for bit. The loops of one call differ in cost by up to 100x (an env decision is 512
steps at small :math:`\mu\Omega` and tens of thousands at large, where the step resolves the
disturbance), so equal *counts* per thread (``prange``'s own split) would often leave one thread
idle; :func:`balanced_parts` balances the estimated costs instead.

The pool pays only if the other cores are free: a pool thread that shares its core with another
process makes the whole call wait for it (measured: an env step twice *slower* on a loaded
2-core machine, 1.5-2x faster on an idle one). So the choice is measured, per process: the
dispatcher times the kernel in use (seconds per unit of estimated cost, median of its last
:data:`SAMPLES` calls) and, every :data:`EXPLORE_EVERY` calls (less often while the other one keeps
losing), the other one; it takes the pool only when the pool is faster by :data:`MARGIN`, so it
follows the machine's load.
``NUMBA_NUM_THREADS=1`` (or ``numba.set_num_threads(1)``, as every task of
:mod:`chatter_gym.execution` does) keeps every call on one thread; :data:`FORCE` pins a kernel.
A process forked from one that ran the pool keeps to one thread (GNU OpenMP is not fork-safe).
"""

from __future__ import annotations

import heapq
import os
import statistics
import time
from collections import deque

import numba
import numpy as np

__all__ = ["run_kernel", "parallel_parts", "loop_costs", "balanced_parts", "FIXED_COST_POWER_TERM",
           "FIXED_COST_RELAY", "EXPLORE_EVERY", "EXPLORE_MAX", "SAMPLES", "MARGIN", "FORCE"]

#: Fixed cost of one loop's call in plain-step equivalents, with and without the |sigma|^rho term:
#: the switching events of one env decision (~32; an event of the super-twisting costs ~70 plain
#: steps, one of the relay ~30: the PPO setting of ``benchmarks/bench_env.py``, timed per loop).
FIXED_COST_POWER_TERM, FIXED_COST_RELAY = 2000.0, 800.0
#: The kernel not in use is timed again after this many eligible calls, twice as many after each
#: trial it lost, up to EXPLORE_MAX (a trial of the slower kernel costs a call at its speed).
EXPLORE_EVERY, EXPLORE_MAX = 64, 1024
#: None: measured choice; True: the pool whenever eligible; False: always one thread.
FORCE: bool | None = None
#: Calls timed per kernel (the median of the last ones decides) and the margin the pool must win by.
SAMPLES, MARGIN = 8, 0.9
_state = {"calls": 0, "rates": {False: deque(maxlen=SAMPLES), True: deque(maxlen=SAMPLES)}, "warm": set(),
          "pool_pid": None, "every": EXPLORE_EVERY}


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


def parallel_parts(nsteps: np.ndarray, has_power_term: np.ndarray, min_steps: int):
    """The parts ``(order, starts)`` of a call on the thread pool, one per numba thread, or
    ``None`` where only one thread can run: one loop, one thread, or fewer than ``min_steps`` steps."""
    if nsteps.size < 2 or int(nsteps.sum()) < min_steps:
        return None
    # GNU OpenMP (numba's pool here) is not fork-safe: a process forked from one that ran the pool
    # keeps to one thread (SB3's subprocess envs and chatter_gym.execution use spawn/forkserver)
    if _state["pool_pid"] not in (None, os.getpid()):
        return None
    threads = numba.get_num_threads()
    if threads < 2:
        return None
    return balanced_parts(loop_costs(nsteps, has_power_term), threads)


def _pool_faster() -> bool:
    return statistics.median(_state["rates"][True]) < MARGIN * statistics.median(_state["rates"][False])


def _use_pool() -> tuple[bool, bool]:
    """(use the pool, this call times the kernel not in use)."""
    if FORCE is not None:
        return FORCE, False
    if not _state["rates"][False] or not _state["rates"][True]:
        serial = bool(_state["rates"][False])
        return serial, serial  # time the one-thread kernel first, then the pool
    _state["calls"] += 1
    faster = _pool_faster()
    if _state["calls"] >= _state["every"]:
        _state["calls"] = 0
        return not faster, True
    return faster, False


def _after_exploring(was_faster: bool) -> None:
    """Explore half as often after each lost trial (to :data:`EXPLORE_MAX`), as often as
    :data:`EXPLORE_EVERY` again once the choice changes."""
    if _pool_faster() == was_faster:
        _state["every"] = min(2 * _state["every"], EXPLORE_MAX)
    else:
        _state["every"] = EXPLORE_EVERY


def run_kernel(serial, pool, args: tuple, nsteps: np.ndarray, has_power_term: np.ndarray, min_steps: int) -> None:
    """``serial(*args)`` or ``pool(*args, order, starts)`` (see the module docstring)."""
    parts = parallel_parts(nsteps, has_power_term, min_steps)
    if parts is None:
        serial(*args)
        return
    use, exploring = _use_pool()
    t0 = time.perf_counter()
    if use:
        _state["pool_pid"] = os.getpid()
        pool(*args, *parts)
    else:
        serial(*args)
    if use not in _state["warm"]:  # a kernel's first call loads its compiled code: not a timing
        _state["warm"].add(use)
        return
    rates = _state["rates"][use]
    if exploring:  # the kernel not in use is judged by its latest time alone: older ones are stale
        was_faster = not use if rates else None
        rates.clear()
    rates.append((time.perf_counter() - t0) / float(loop_costs(nsteps, has_power_term).sum()))
    if exploring and was_faster is not None:
        _after_exploring(was_faster)
