"""The scalar path of 3-state loops (the fast path ``fast._fast_steps3`` and the careful step of
kernel/careful3.py) gives the generic fast path's and careful step's numbers bit for bit: switches,
double crossings, Zeno freezes (real sliding), divergence flags, records and every metric, on seeded
random loops of every controller family."""

import numpy as np
import pytest

from chatter_gym import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.sim import LoopBatch
from chatter_gym.sim import batch as batch_mod
from chatter_gym.sim._kernel import layout
from chatter_gym.sim._kernel.driver import (kernels, run_batch, run_batch_generic, run_batch_serial,
                                            run_batch_serial_generic, scalar_path)


def _random_case(rng):
    """A 3-state loop (first-order plant and second-order actuator, or the other way round, some
    unstable), a controller of any family and a disturbance; dt coarse at times, for Zeno freezes."""
    mu = 10 ** rng.uniform(-3.5, -1)
    kind = rng.integers(4)
    if kind == 0:
        loop = Loop.second_order_actuator(mu)
    elif kind == 1:
        loop = Loop.from_coefficients([1.0], [1.0, rng.uniform(0, 2), rng.uniform(0, 2)], [1.0], [mu, 1.0])
    elif kind == 2:  # unstable plant: the weaker controllers let it diverge
        loop = Loop.from_coefficients([1.0], [1.0, -rng.uniform(1, 30)], [1.0], [mu * mu, 2 * mu, 1.0])
    else:  # relative degree 1: the STA slides (real sliding, Zeno freezes on the grid)
        k = 10 ** rng.uniform(1, 3)
        loop = Loop.from_coefficients([k, 3 * k, 2 * k], [1.0, 7.0, 12.0, 0.0])
    fam = 0 if kind == 3 else rng.integers(5)
    gain = 10 ** rng.uniform(-1, 1.3)
    if fam == 0:
        ctrl = SuperTwisting(gain, 10 ** rng.uniform(-1, 1.5), rho=float(rng.choice([0.5, 1 / 3, 0.6, 0.75])))
    elif fam == 1:
        ctrl = PowerFractional(gain, rho=float(rng.choice([1 / 3, 0.5, 0.7])))
    elif fam == 2:
        ctrl = FirstOrderSMC(gain)
    elif fam == 3:
        ctrl = FirstOrderSMC(gain, hysteresis=10 ** rng.uniform(-5, -2))
    else:
        ctrl = FirstOrderSMC(gain, boundary_layer=10 ** rng.uniform(-5, -2))
    dist = Disturbance(rng.uniform(0, 2), 10 ** rng.uniform(-0.5, 2), rng.uniform(0, 6.3)) if rng.random() < 0.8 \
        else Disturbance()
    return loop, ctrl, dist


def _cases(seed):
    """12 random 3-state loops, two of the RL env's and a 4-state one (the 3-state ones are then padded in the batch; the
    4-state one takes the generic path), a third of them on steps 30x coarser: many events per step."""
    rng = np.random.default_rng(seed)
    cases = [_random_case(rng) for _ in range(12)]
    for ctrl in (SuperTwisting(1.5 * 10 ** 0.5, 11.0), FirstOrderSMC(1.1)):  # the RL env's loops: chattering
        cases.append((Loop.second_order_actuator(10 ** rng.uniform(-3, -1.5)), ctrl, Disturbance(1.0, 10.0)))
    cases.append((Loop.from_coefficients([1.0], [1.0, 1.0, 0.0], [1.0], [1e-4, 2e-2, 1.0]), SuperTwisting(3.0, 2.0),
                  Disturbance(1.0, 2.0)))
    return cases, np.where(rng.random(len(cases)) < 0.3, 30.0, 1.0)


def _run(seed, kernel, monkeypatch, three_states_only=False, event_rtol=layout.NEWTON_RTOL):
    monkeypatch.setattr(batch_mod, "run_kernel", lambda serial, pool, args, *rest, **kw: kernel(args))
    cases, dt_factor = _cases(seed)
    if three_states_only:
        cases, dt_factor = cases[:-1], dt_factor[:-1]  # the last case is the 4-state one
    loops, ctrls, dists = (list(c) for c in zip(*cases))
    b = LoopBatch(loops, ctrls, dists, x0=0.02)
    b = LoopBatch(loops, ctrls, dists, x0=0.02, dt=b.dt * dt_factor)
    m1 = b.advance(0.8, measure_from=0.2, event_rtol=event_rtol)
    m2 = b.advance(0.4, record_every=5, event_rtol=event_rtol)
    return [b.X, b.modes, b.marks, b.t, b.diverged] + [m[k] for m in (m1, m2) for k in sorted(m)]


@pytest.mark.parametrize("seed", range(4))
def test_scalar_path_equals_the_generic_one_bit_for_bit(seed, monkeypatch):
    ref = _run(seed, lambda args: run_batch_serial_generic(*args[:-1]), monkeypatch)
    new = _run(seed, lambda args: run_batch_serial(*args), monkeypatch)
    assert len(ref) == len(new)
    for a, b in zip(ref, new):
        assert np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == "f")


@pytest.mark.parametrize("seed", range(2))
def test_scalar_path_equals_the_generic_one_at_the_envs_event_tolerance(seed, monkeypatch):
    """The Newton on an event stops earlier (chatter_gym.envs.core.EVENT_RTOL): both paths at the same iterate."""
    from chatter_gym.envs.core import EVENT_RTOL

    ref = _run(seed, lambda args: run_batch_serial_generic(*args[:-1]), monkeypatch, event_rtol=EVENT_RTOL)
    new = _run(seed, lambda args: run_batch_serial(*args), monkeypatch, event_rtol=EVENT_RTOL)
    strict = _run(seed, lambda args: run_batch_serial(*args), monkeypatch)
    assert not np.array_equal(strict[0], new[0])  # the tolerance reached the careful steps
    assert len(ref) == len(new)
    for a, b in zip(ref, new):
        assert np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == "f")


@pytest.mark.parametrize("seed", range(2))
def test_the_3_state_kernel_without_the_generic_paths_gives_the_generic_bits(seed, monkeypatch):
    """generic=None (what a batch of 3-state loops runs: the generic paths pruned at compile time)."""
    ref = _run(seed, lambda args: run_batch_serial_generic(*args[:-1]), monkeypatch, three_states_only=True)
    new = _run(seed, lambda args: run_batch_serial(*args), monkeypatch, three_states_only=True)
    seen = []
    _run(seed, lambda args: seen.append(args[-1]), monkeypatch, three_states_only=True)
    assert seen == [None, None]  # the batch ran the pruned specialisation
    for a, b in zip(ref, new):
        assert np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == "f")


def test_a_batch_without_3_state_loops_runs_the_generic_kernel_alone(monkeypatch):
    """run_batch_serial_generic (the scalar path not compiled) gives the bits of the kernel with both paths."""
    loops = [Loop.from_coefficients([1.0], [1.0, a, 0.0], [1.0], [1e-4, 2e-2, 1.0]) for a in (0.5, 1.0)]
    loops.append(Loop.from_coefficients([1.0], [1.0, 2.0, 1.0, 0.0], [1.0], [1e-4, 2e-2, 1.0]))  # 5 states, 4 above
    ctrls = [SuperTwisting(3.0, 2.0), FirstOrderSMC(1.5, hysteresis=1e-4), PowerFractional(2.0, rho=1 / 3)]
    out, used = {}, []
    for both in (False, True):
        def kernel(serial, args):
            used.append(serial)
            if both:  # the same loops through the kernel with both paths compiled
                run_batch_serial(*args, layout.TRUE)
            else:
                serial(*args)

        monkeypatch.setattr(batch_mod, "run_kernel", lambda serial, pool, args, *a, **kw: kernel(serial, args))
        b = LoopBatch(loops, ctrls, Disturbance(1.0, 3.0), x0=0.02)
        m = b.advance(0.5, measure_from=0.1)
        out[both] = [b.X, b.modes, b.marks] + [m[k] for k in sorted(m)]
    assert used == [run_batch_serial_generic] * 2 and out[False][0].shape[1] == 6  # 5 states padded, and v
    assert np.abs(out[False][0]).max() > 0.0
    for a, b in zip(out[False], out[True]):
        assert np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == "f")


def test_a_batch_runs_the_kernel_of_the_paths_its_loops_take(monkeypatch):
    used = []
    monkeypatch.setattr(batch_mod, "run_kernel",
                        lambda serial, pool, args, *a, **kw: used.append((serial, pool, args[22:])))
    loop4 = Loop.from_coefficients([1.0], [1.0, 1.0, 0.0], [1.0], [1e-4, 2e-2, 1.0])
    LoopBatch([Loop.second_order_actuator(0.01)] * 2, SuperTwisting(3.0, 2.0)).advance(0.01)
    LoopBatch([Loop.second_order_actuator(0.01), loop4], SuperTwisting(3.0, 2.0)).advance(0.01)
    LoopBatch([loop4], SuperTwisting(3.0, 2.0)).advance(0.01)
    # generic None: pruned for 3-state loops only; no 3-state loop: the kernel without the scalar path
    assert used == [(run_batch_serial, run_batch, (None,)), (run_batch_serial, run_batch, (layout.TRUE,)),
                    (run_batch_serial_generic, run_batch_generic, ())]


def test_the_cases_switch_freeze_and_diverge(monkeypatch):
    """The random cases above exercise what the scalar path must reproduce: many switches, Zeno
    freezes of real sliding and divergences."""
    seen = {"events": 0, "zeno": 0, "diverged": 0}
    for seed in range(4):
        _run(seed, lambda args: _spy(args, seen), monkeypatch)
    assert seen["events"] > 1000 and seen["zeno"] > 0 and seen["diverged"] > 0, seen


def _spy(args, seen):
    run_batch_serial(*args)
    met = args[18]
    seen["events"] += int(met[:, layout.M_NEV].sum())
    seen["zeno"] += int((met[:, layout.M_ZENO] > 0).sum())
    seen["diverged"] += int((met[:, layout.M_DIVERGED] > 0).sum())


def test_dispatch_takes_the_scalar_path_for_3_state_loops_only():
    assert scalar_path(3)
    assert not any(scalar_path(n) for n in (1, 2, 4, 5, 8))
    # kernels() decides on the batch at once in numpy: the same rule as scalar_path's
    for n in (1, 2, 3, 4, 5, 8):
        assert (kernels(np.array([n, n]))[0] is run_batch_serial) == bool(scalar_path(n))
