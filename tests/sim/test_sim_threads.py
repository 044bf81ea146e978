"""The kernel dispatch: one thread by default, the pool when asked, with balanced parts of the loops
per thread (both kernels give the same bits: tests/sim/test_sim_core.py)."""

import numpy as np
import pytest

from chatter_gym.sim import threads
from chatter_gym.sim.threads import balanced_parts, loop_costs

BIG, POWER = np.array([5000, 5000]), np.array([True, False])


@pytest.fixture
def two_cores(monkeypatch):
    """numba with two threads, no NUMBA_NUM_THREADS from the user, nothing asked, no pool run yet."""
    monkeypatch.setattr(threads.numba, "get_num_threads", lambda: 2)
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    monkeypatch.setattr(threads, "_state", {"threads": None, "pool_pid": None})


def _kernels():
    used = []
    return used, (lambda *a: used.append("serial")), (lambda *a: used.append(("pool", len(a[-1]) - 1)))


def test_balanced_parts_partition_the_loops():
    cost = loop_costs(np.array([512, 512, 21295, 4110, 512, 8338, 0, 1565]), np.array([1, 1, 0, 0, 1, 1, 1, 0], bool))
    assert cost[6] == 0.0 and cost[2] == 21295 + 800 and cost[0] == 512 + 2000
    order, starts = balanced_parts(cost, 2)
    assert sorted(order.tolist()) == list(range(8)) and starts.tolist()[0] == 0 and starts[-1] == 8
    loads = [cost[order[starts[p]:starts[p + 1]]].sum() for p in range(2)]
    assert max(loads) <= cost.sum() / 2 + cost.max() / 2  # the list-scheduling bound
    order, starts = balanced_parts(cost[:1], 4)
    assert order.tolist() == [0] and starts.tolist() == [0, 1]


def test_one_thread_by_default_every_time(two_cores):
    """No timing and no exploration: a big call runs on one thread, call after call."""
    used, serial, pool = _kernels()
    for _ in range(300):
        threads.run_kernel(serial, pool, (), BIG, POWER, 4000)
    assert used == ["serial"] * 300 and threads.requested_threads() == 1


def test_the_pool_when_asked(two_cores):
    used, serial, pool = _kernels()
    threads.run_kernel(serial, pool, (), BIG, POWER, 4000, threads=2)  # for one call
    with threads.use_threads(2):  # for a block
        threads.run_kernel(serial, pool, (), BIG, POWER, 4000)
        threads.run_kernel(serial, pool, (), np.array([100, 100]), POWER, 4000)  # too small: one thread
        threads.run_kernel(serial, pool, (), np.array([9000]), POWER, 4000)  # one loop: one thread
    threads.run_kernel(serial, pool, (), BIG, POWER, 4000)  # the previous setting again
    assert used == [("pool", 2), ("pool", 2), "serial", "serial", "serial"]
    used.clear()
    threads.set_threads(8)  # more than numba has: numba's count
    threads.run_kernel(serial, pool, (), np.array([5000, 5000, 5000]), np.array([True] * 3), 4000)
    threads.set_threads(1)
    threads.run_kernel(serial, pool, (), BIG, POWER, 4000)
    assert used == [("pool", 2), "serial"]


def test_numba_num_threads_set_by_the_user_asks_for_the_pool(two_cores, monkeypatch):
    used, serial, pool = _kernels()
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    threads.run_kernel(serial, pool, (), BIG, POWER, 4000)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    threads.run_kernel(serial, pool, (), BIG, POWER, 4000)
    assert used == [("pool", 2), "serial"]


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2"])
def test_a_thread_count_below_one_or_not_an_integer_is_refused(bad):
    with pytest.raises(ValueError, match="threads"):
        threads.set_threads(bad)
    with pytest.raises(ValueError, match="threads"):
        threads.parallel_parts(BIG, POWER, 4000, threads=bad)


def test_worker_processes_run_the_kernel_on_one_thread(monkeypatch):
    """Every task of chatter_gym.execution (a seed, a sweep chunk) sets numba to one thread: its
    calls never take the pool, even when asked, so parallel workers do not oversubscribe the cores."""
    import numba

    from chatter_gym.execution import run_single_threaded

    monkeypatch.setattr(threads, "_state", {"threads": None, "pool_pid": None})
    old = numba.get_num_threads()
    try:
        parts = run_single_threaded(threads.parallel_parts, (BIG, POWER, 4000, 2))
    finally:
        numba.set_num_threads(old)
    assert parts is None


def test_a_forked_child_of_a_pool_user_keeps_to_one_thread(two_cores, monkeypatch):
    """GNU OpenMP is not fork-safe: after the pool ran in a parent process, a forked child
    (another pid) never enters it."""
    monkeypatch.setitem(threads._state, "pool_pid", -1)  # the pool ran in another process
    assert threads.parallel_parts(BIG, POWER, 4000, threads=2) is None
    monkeypatch.setitem(threads._state, "pool_pid", None)
    assert threads.parallel_parts(BIG, POWER, 4000, threads=2) is not None
