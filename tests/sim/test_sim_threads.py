"""The kernel dispatch: balanced parts of the loops per thread, and the measured choice of kernel
(both kernels give the same bits: tests/sim/test_sim_core.py)."""

from collections import deque

import numpy as np

from chatter_gym.sim import threads
from chatter_gym.sim.threads import balanced_parts, loop_costs


def test_balanced_parts_partition_the_loops():
    cost = loop_costs(np.array([512, 512, 21295, 4110, 512, 8338, 0, 1565]), np.array([1, 1, 0, 0, 1, 1, 1, 0], bool))
    assert cost[6] == 0.0 and cost[2] == 21295 + 800 and cost[0] == 512 + 2000
    order, starts = balanced_parts(cost, 2)
    assert sorted(order.tolist()) == list(range(8)) and starts.tolist()[0] == 0 and starts[-1] == 8
    loads = [cost[order[starts[p]:starts[p + 1]]].sum() for p in range(2)]
    assert max(loads) <= cost.sum() / 2 + cost.max() / 2  # the list-scheduling bound
    order, starts = balanced_parts(cost[:1], 4)
    assert order.tolist() == [0] and starts.tolist() == [0, 1]


def test_the_kernel_choice_is_measured_and_revisited(monkeypatch):
    """Both kernels are timed first (each first call, which loads its code, untimed); then the
    faster runs, and the other is tried after EXPLORE_EVERY calls, less often while it loses."""
    monkeypatch.setattr(threads, "_state", {"calls": 0, "rates": {False: deque(maxlen=8), True: deque(maxlen=8)},
                                             "warm": set(), "pool_pid": None, "every": threads.EXPLORE_EVERY})
    monkeypatch.setattr(threads.numba, "get_num_threads", lambda: 2)
    used = []
    serial = lambda *a: used.append(False)  # noqa: E731
    pool = lambda *a: used.append(True)  # noqa: E731
    nsteps, power = np.array([5000, 5000]), np.array([True, False])
    for _ in range(4):
        threads.run_kernel(serial, pool, (), nsteps, power, 4000)
    assert used == [False, False, True, True]
    used.clear()
    threads.run_kernel(serial, pool, (), np.array([100, 100]), power, 4000)  # small: one thread, not timed
    assert used == [False]

    state = threads._state
    state["rates"] = {False: deque([2.0], 8), True: deque([1.0], 8)}  # the pool measured faster
    state["calls"] = 0
    choices = [threads._use_pool() for _ in range(threads.EXPLORE_EVERY)]
    assert choices[:-1] == [(True, False)] * (threads.EXPLORE_EVERY - 1) and choices[-1] == (False, True)
    threads._after_exploring(True)  # the one thread lost its trial: tried half as often
    assert state["every"] == 2 * threads.EXPLORE_EVERY
    for _ in range(10):
        threads._after_exploring(True)
    assert state["every"] == threads.EXPLORE_MAX
    state["rates"][False] = deque([0.5], 8)  # its trial won: the choice changes, trials as often as at first
    threads._after_exploring(True)
    assert state["every"] == threads.EXPLORE_EVERY and threads._use_pool() == (False, False)


def test_worker_processes_run_the_kernel_on_one_thread():
    """Every task of chatter_gym.execution (a seed, a sweep chunk) sets numba to one thread: its
    calls never take the pool, so parallel workers do not oversubscribe the cores."""
    import numba

    from chatter_gym.execution import run_single_threaded

    old = numba.get_num_threads()
    try:
        parts = run_single_threaded(threads.parallel_parts, (np.array([9000, 9000]), np.array([True, True]), 4000))
    finally:
        numba.set_num_threads(old)
    assert parts is None


def test_a_forked_child_of_a_pool_user_keeps_to_one_thread(monkeypatch):
    """GNU OpenMP is not fork-safe: after the pool ran in a parent process, a forked child
    (another pid) never enters it."""
    monkeypatch.setattr(threads.numba, "get_num_threads", lambda: 2)
    monkeypatch.setitem(threads._state, "pool_pid", -1)  # the pool ran in another process
    assert threads.parallel_parts(np.array([9000, 9000]), np.array([True, True]), 4000) is None
    monkeypatch.setitem(threads._state, "pool_pid", None)
    assert threads.parallel_parts(np.array([9000, 9000]), np.array([True, True]), 4000) is not None
