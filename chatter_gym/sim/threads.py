r"""How :class:`~chatter_gym.sim.LoopBatch` spreads the loops of one kernel call over the threads.

The thread-parallel kernel runs one *part* of the loops per thread, each part's loops one after
the other; a part's loops are chosen here so that the parts cost about the same. The loops of
one call differ in cost by up to 100x (an env decision is 512 steps at small :math:`\mu\Omega` and
tens of thousands at large, where the step resolves the disturbance), so equal *counts* per
thread (the default split of ``prange``) would often leave one thread idle for most of the call.
The parts change only which thread runs a loop, never its arithmetic: the results are those of
the one-thread kernel, bit for bit.
"""

from __future__ import annotations

import heapq

import numba
import numpy as np

__all__ = ["parallel_parts", "loop_costs", "balanced_parts", "FIXED_COST_POWER_TERM", "FIXED_COST_RELAY"]

#: Fixed cost of one loop's call in plain-step equivalents, with and without the |sigma|^rho term:
#: the switching events of one env decision (~32; an event of the super-twisting costs ~70 plain
#: steps, one of the relay ~30: the PPO setting of ``benchmarks/bench_env.py``, timed per loop).
FIXED_COST_POWER_TERM, FIXED_COST_RELAY = 2000.0, 800.0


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
    ``None`` for the one-thread kernel: one loop, one thread, or fewer than ``min_steps`` steps."""
    threads = numba.get_num_threads()
    if nsteps.size < 2 or threads < 2 or int(nsteps.sum()) < min_steps:
        return None
    return balanced_parts(loop_costs(nsteps, has_power_term), threads)
