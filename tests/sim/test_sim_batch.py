"""LoopBatch as the only writer of the kernel's arrays: vectorised gains, loop replacement with
sigma and its derivatives continuous, explicit v0, and row assignment."""

import numpy as np
import pytest

from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.sim import LoopBatch, controller_row


def _batch(loops, **kw):
    return LoopBatch(loops, SuperTwisting(2.0, 1.0), Disturbance(1.0, 3.0), x0=0.1, **kw)


def test_controller_rows_are_the_rows_of_the_dataclasses():
    rng = np.random.default_rng(0)
    sta = rng.random(6) < 0.5
    k1, k2, M = rng.uniform(0.1, 5, 6), rng.uniform(0.1, 5, 6), rng.uniform(0.1, 5, 6)
    rows = LoopBatch.controller_rows(sta, k1, k2, M)
    for i in range(6):
        ctrl = SuperTwisting(k1[i], k2[i]) if sta[i] else FirstOrderSMC(M[i])
        assert np.array_equal(rows[i], controller_row(ctrl))


def test_set_gains_writes_rows_and_zeroes_the_relay_integrator():
    b = _batch([Loop.second_order_actuator(0.01)] * 3, v0=[0.5, -0.5, 0.25])
    assert list(b.X[:, -1]) == [0.5, -0.5, 0.25]
    rows = b.set_gains([0, 2], np.array([True, False]), [3.0, 3.0], [4.0, 4.0], [1.5, 1.5])
    assert np.array_equal(b.ctrl[[0, 2]], rows)
    assert np.array_equal(b.ctrl[1], controller_row(SuperTwisting(2.0, 1.0)))
    assert list(b.X[:, -1]) == [0.5, -0.5, 0.0]


def test_v0_must_be_finite():
    with pytest.raises(ValueError, match="v0"):
        _batch([Loop.second_order_actuator(0.01)], v0=np.nan)


@pytest.mark.parametrize("make", [
    lambda mu: Loop.second_order_actuator(mu),                                      # 3 states
    lambda mu: Loop.from_coefficients([1.0, 1.0], [1.0, 1.0, 1.0], [1.0], [mu * mu, 2 * mu, 1.0]),  # 4
    lambda mu: Loop.from_coefficients([1.0], [1.0, 0.0], [1.0], [mu, 1.0]),            # 2
])
def test_replace_loops_keeps_sigma_and_its_derivatives_continuous(make):
    b = _batch([make(0.01), make(0.02)])
    b.advance(0.3)
    n = int(b.nx[0])
    obs = lambda C, A: np.stack([C @ np.linalg.matrix_power(A, k) for k in range(n)])  # noqa: E731
    before = obs(b.C[1, :n], b.A[1, :n, :n]) @ b.X[1, :n]
    v, t, x0_other = b.X[1, -1], b.t[1], b.X[0].copy()
    b.replace_loops(1, [make(0.05)], 1e-4)
    after = obs(b.C[1, :n], b.A[1, :n, :n]) @ b.X[1, :n]
    assert np.allclose(after, before, rtol=1e-9, atol=1e-12 * np.abs(before).max())
    assert b.X[1, -1] == v and b.t[1] == t and b.dt[1] == 1e-4 and b.loops[1] == make(0.05)
    assert np.array_equal(b.X[0], x0_other)
    np.testing.assert_array_equal(b.A[1, :n, :n], b.realizations[1].A)


def test_replace_loops_of_many_rows_is_row_by_row_bit_for_bit():
    """One call for many rows (stacked observability matrices and solves, loops of mixed state
    dimensions) writes the numbers one call per row writes: a vector env drifting 16 sub-envs and a
    single env drifting one run the same arithmetic."""
    three = lambda mu: Loop.second_order_actuator(mu)  # noqa: E731
    four = lambda mu: Loop.from_coefficients([1.0, 1.0], [1.0, 1.0, 1.0], [1.0], [mu * mu, 2 * mu, 1.0])  # noqa: E731
    makes = [three, four, three, three, four, three]
    rng = np.random.default_rng(4)
    mus = rng.uniform(0.005, 0.05, (2, len(makes)))
    mk = lambda: _batch([m(mu) for m, mu in zip(makes, mus[0])])  # noqa: E731
    whole, single = mk(), mk()
    whole.advance(0.2)
    single.advance(0.2)
    rows, new = [5, 0, 1, 3, 4], [makes[i](mus[1, i]) for i in (5, 0, 1, 3, 4)]
    whole.replace_loops(rows, new, np.linspace(1e-4, 2e-4, 5))
    for j, i in enumerate(rows):
        single.replace_loops(i, [new[j]], np.linspace(1e-4, 2e-4, 5)[j])
    for name in ("X", "A", "Bu", "Bf", "C", "Cu", "dt", "state_bounds"):
        assert getattr(whole, name).tobytes() == getattr(single, name).tobytes(), name
    assert whole.loops == single.loops and not np.array_equal(whole.X[2], 0)


def test_observability_of_a_stack_is_each_loops_own():
    from chatter_gym.sim.realization import observability, realize
    rs = [realize(Loop.from_coefficients([1.0, 0.5], [1.0, 0.3, 2.0], [1.0], [mu * mu, 2 * mu, 1.0]))
          for mu in (0.01, 0.02, 0.3)]
    stacked = observability(np.stack([r.C for r in rs]), np.stack([r.A for r in rs]))
    for j, r in enumerate(rs):
        one = observability(r.C, r.A)
        assert one.shape == (4, 4) and stacked[j].tobytes() == one.tobytes()
        assert np.allclose(one[2], r.C @ r.A @ r.A, rtol=1e-12, atol=0)


def test_replace_loops_refuses_another_state_dimension():
    b = _batch([Loop.second_order_actuator(0.01)])
    with pytest.raises(ValueError, match="states"):
        b.replace_loops(0, [Loop.from_coefficients([1.0], [1.0, 0.0], [1.0], [0.01, 1.0])], 1e-4)


def test_assign_copies_every_per_loop_array():
    mk = lambda mu: _batch([Loop.second_order_actuator(mu)] * 3)  # noqa: E731
    big, sub = mk(0.01), mk(0.05)
    sub.advance(0.2)
    big.assign([0, 2], LoopBatch([sub.loops[0]] * 2, SuperTwisting(2.0, 1.0), Disturbance(1.0, 3.0), x0=0.1))
    whole = mk(0.05)
    big.assign([0, 1, 2], sub)
    for name, val in vars(sub).items():  # every array of LoopBatch, including any added later
        if isinstance(val, np.ndarray):
            assert np.array_equal(getattr(big, name), val, equal_nan=True), name
    assert big.loops == sub.loops and all(a is b for a, b in zip(big.realizations, sub.realizations))
    with pytest.raises(ValueError, match="rows"):
        whole.assign([0, 1], sub)


def test_rows_of_equal_loops_match_a_batch_of_one():
    """Construction computes the step, bounds and initial state once per distinct loop: each row is
    still what a batch of that loop alone holds, bit for bit."""
    a, b = Loop.second_order_actuator(0.01), Loop.second_order_actuator(0.1)
    ctrl = FirstOrderSMC(1.0, boundary_layer=1e-9)  # a thin layer: the phase crossover is used too
    batch = LoopBatch([a, b, a, b], ctrl, Disturbance(1.0, 3.0), x0=[0.1, 0.2, 0.1, 0.3])
    for i, (lp, x0) in enumerate([(a, 0.1), (b, 0.2), (a, 0.1), (b, 0.3)]):
        one = LoopBatch(lp, ctrl, Disturbance(1.0, 3.0), x0=x0)
        assert batch.dt[i] == one.dt[0]
        assert np.array_equal(batch.X[i], one.X[0]) and np.array_equal(batch.ctrl[i], one.ctrl[0])
        assert np.array_equal(batch.state_bounds[i], one.state_bounds[0])


def test_advance_without_metrics_moves_the_state_as_with_them():
    lp = Loop.second_order_actuator(0.01)
    full, bare = _batch([lp] * 2), _batch([lp] * 2)
    m = full.advance([0.3, 0.2], record_every=5)
    out = bare.advance([0.3, 0.2], record_every=5, metrics=False)
    assert sorted(out) == ["diverged", "record"] and "amplitude" in m
    assert np.array_equal(full.X, bare.X) and np.array_equal(full.t, bare.t)
    assert np.array_equal(m["record"], out["record"], equal_nan=True)


@pytest.mark.parametrize("state0, match", [
    ("abc", r"^state0 must be a real number or an array of them, got 'abc'"),
    ([1.0, "x", 3.0], r"^state0 must be a real number"),
    ([1.0, 2.0], r"^state0\[0\] must be 3 finite numbers"),
    ([1.0, float("nan"), 0.0], r"^state0\[0\] must be 3 finite numbers"),
])
def test_a_bad_initial_state_is_refused_by_name(state0, match):
    from chatter_gym import Loop, SuperTwisting, simulate

    with pytest.raises(ValueError, match=match):
        simulate(Loop.second_order_actuator(0.01), SuperTwisting(1.5, 1.1), state0=state0)


def test_a_bad_batch_initial_state_names_its_row():
    from chatter_gym import Loop, SuperTwisting

    loop = Loop.second_order_actuator(0.01)
    with pytest.raises(ValueError, match=r"^state0\[1\] must be a real number"):
        LoopBatch([loop, loop], [SuperTwisting(1.5, 1.1)] * 2, state0=[[0.0, 0.0, 1.0], "abc"])


@pytest.mark.parametrize("dt, match", [
    (0.0, r"^dt must be finite and > 0 everywhere, got 0.0"),
    ([1e-4, -1e-4], r"^dt must be finite and > 0 everywhere"),
    (float("inf"), r"^dt must be finite and > 0 everywhere"),
    ("1e-4", r"^dt must be a real number or an array of them, got '1e-4'"),
    ([1e-4, 1e-4, 1e-4], r"^dt must be one real number or 2 of them"),
])
def test_a_bad_step_is_refused_by_name_at_construction_and_replacement(dt, match):
    loop = Loop.second_order_actuator(0.01)
    with pytest.raises(ValueError, match=match):
        LoopBatch([loop, loop], [SuperTwisting(1.5, 1.1)] * 2, dt=dt)
    b = LoopBatch([loop, loop], [SuperTwisting(1.5, 1.1)] * 2, dt=1e-4)
    with pytest.raises(ValueError, match=match):
        b.replace_loops([0, 1], [loop, loop], dt)
    assert np.array_equal(b.dt, [1e-4, 1e-4])  # a refused replacement leaves the batch as it was
