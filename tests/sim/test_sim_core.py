"""Simulator API: batch parity, bad input, divergence, records, CLI."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import signal

from chatter_gym import (Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting, TransferFunction, simulate,
                         simulate_batch)
from chatter_gym.sim import LoopBatch, realize
from chatter_gym.sim import batch as batch_mod
from chatter_gym.sim._kernel.driver import SCALAR_STATES, kernels, run_batch_generic

CASES = [
    (Loop.second_order_actuator(0.01), SuperTwisting(4.74, 11.0), Disturbance(1.0, 10.0)),
    (Loop.second_order_actuator(0.05), FirstOrderSMC(1.1, hysteresis=1e-3), Disturbance(1.0, 3.0)),
    (Loop.from_coefficients([1, 1], [1, 1, 1], [1], [1e-4, 1e-2, 1]), PowerFractional(1.0, 1 / 3), Disturbance()),
    (Loop.second_order_actuator(0.02), FirstOrderSMC(2.0, boundary_layer=1e-3), Disturbance(1.0, 5.0)),
]


def test_batch_equals_single_runs_bit_for_bit():
    loops, ctrls, dists = zip(*CASES)
    batch = simulate_batch(loops, ctrls, dists, t_final=3.0)
    for (lp, c, d), rb in zip(CASES, batch):
        rs = simulate(lp, c, d, t_final=3.0)
        assert rs.to_dict() == rb.to_dict()


@pytest.mark.parametrize("no_3_state_loop", [False, True])
def test_batch_parallel_and_serial_kernels_agree(no_3_state_loop):
    """The thread-parallel kernel and the one-thread kernel run the same per-loop code (both entry
    points of the generic path alone too: driver.kernels)."""
    cases = [c for c in CASES if LoopBatch(*c).nx[0] != SCALAR_STATES] if no_3_state_loop else CASES
    loops, ctrls, dists = zip(*(cases * 8))
    a = LoopBatch(loops, ctrls, dists)
    b = LoopBatch(loops, ctrls, dists)
    assert (kernels(a.nx)[1] is run_batch_generic) == no_3_state_loop
    assert int(np.rint(4.0 / a.dt).sum()) >= batch_mod.PARALLEL_MIN_STEPS  # a takes the parallel path
    ma = a.advance(4.0, threads=2)  # the pool, asked for (one thread by default)
    old = batch_mod.PARALLEL_MIN_STEPS
    batch_mod.PARALLEL_MIN_STEPS = 10 ** 18  # force the serial path
    try:
        mb = b.advance(4.0)
    finally:
        batch_mod.PARALLEL_MIN_STEPS = old
    assert np.array_equal(a.X, b.X)
    for k in ("amplitude", "frequency", "power"):
        assert np.array_equal(ma[k], mb[k])


def test_state_carries_over_between_advances():
    lp, c, d = CASES[0]
    one = LoopBatch(lp, c, d)
    one.advance(2.0)
    two = LoopBatch(lp, c, d)
    two.advance(1.0)
    two.advance(1.0)
    # not bit for bit: the grid times t0 + k h round differently, and a step merge near a switch
    # cannot straddle the boundary between calls
    assert np.allclose(one.X, two.X, rtol=1e-9, atol=1e-12 * np.abs(one.X).max())
    assert one.t[0] == pytest.approx(two.t[0], rel=1e-15)


def test_record_is_decimated_and_matches_metrics():
    lp, c, d = CASES[0]
    r = simulate(lp, c, d, t_final=2.0, record_every=4)
    tr = r.trajectory
    assert tr["t"].size > 100 and np.all(np.diff(tr["t"]) > 0)
    assert np.abs(tr["sigma"]).max() <= r.amplitude * (1 + 1e-12)
    assert np.abs(tr["sigma"]).max() > 0.99 * r.amplitude  # Hermite-refined sup vs samples


def test_general_loop_accepts_scipy_lti():
    lti = signal.TransferFunction([1, 1], [1, 1, 1])
    lp = Loop(lti, TransferFunction((1.0,), (0.01, 1.0)))
    assert lp.W.relative_degree == 2
    rz = realize(lp)
    w = 3.7
    Wjw = rz.C @ np.linalg.solve(1j * w * np.eye(rz.n) - rz.A, rz.Bu)
    assert abs(Wjw - lp.W(1j * w)) < 1e-12 * abs(lp.W(1j * w))


def test_sta_on_002_example_1_frequency():
    """002 Example 1: STA (gamma = 0.8, lambda = 0.6) on (s+1)/(s^2+s+1) with 1/(0.01 s+1): the
    paper's simulation gives 64.96 rad/s; ours is 65.14 and converged (docs/reproduction.md)."""
    lp = Loop.from_coefficients([1, 1], [1, 1, 1], [1], [0.01, 1])
    r = simulate(lp, SuperTwisting(0.6, 0.8), x0=0.01)
    assert r.steady and abs(r.frequency - 64.96) / 64.96 < 5e-3


@pytest.mark.parametrize("bad, name", [
    (lambda: Loop.second_order_actuator(0.0), "mu"),
    (lambda: Loop.second_order_actuator(float("nan")), "mu"),
    (lambda: SuperTwisting(-1.0, 1.0), "k1"),
    (lambda: SuperTwisting(1.0, -1.0), "k2"),
    (lambda: SuperTwisting(1.0, 1.0, rho=1.0), "rho"),
    (lambda: PowerFractional(1.0, rho=0.0), "rho"),
    (lambda: FirstOrderSMC(float("inf")), "M"),
    (lambda: FirstOrderSMC(1.0, hysteresis=-1.0), "hysteresis"),
    (lambda: Disturbance(alpha=-1.0), "alpha"),
    (lambda: Disturbance(1.0, Omega=0.0), "Omega"),
    (lambda: TransferFunction((1.0, 0.0, 0.0), (1.0, 1.0)), "proper"),
    (lambda: Loop(TransferFunction((1.0, 0.0), (1.0, 1.0))), "plant"),
    (lambda: LoopBatch(Loop.second_order_actuator(0.01), SuperTwisting(1, 1), dt=-1.0), "dt"),
    (lambda: LoopBatch(Loop.second_order_actuator(0.01), SuperTwisting(1, 1), x0=float("nan")), "x0"),
    (lambda: simulate(Loop.second_order_actuator(0.01), SuperTwisting(1, 1), t_final=-2.0), "t_final"),
])
def test_bad_input_raises_value_error_naming_the_parameter(bad, name):
    with pytest.raises(ValueError, match=name):
        bad()


def test_blow_up_is_flagged_never_nan():
    # an unstable plant the relay cannot hold: sigma grows exponentially
    lp = Loop.from_coefficients([1.0], [1.0, -5.0], [1.0], [0.1, 1.0])
    r = simulate(lp, FirstOrderSMC(0.1), x0=10.0, t_final=20.0)
    assert r.diverged
    vals = [v for v in r.to_dict().values() if isinstance(v, float)]
    assert all(math.isfinite(v) for v in vals)


def test_cli_simulate_json_keys():
    out = subprocess.run([sys.executable, "-m", "chatter_gym.cli", "simulate", "--controller", "fosmc",
                          "--M", "66", "--mu", "0.1", "--json"], capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    for k in ("amplitude", "half_peak_to_peak", "first_harmonic", "frequency", "power",
              "power_first_harmonic", "t_final", "dt"):
        assert isinstance(d[k], float) and math.isfinite(d[k])
    assert abs(d["frequency"] - 9.7800969) < 1e-5


def test_cli_bad_input_exits_2_with_message():
    out = subprocess.run([sys.executable, "-m", "chatter_gym.cli", "simulate", "--mu", "-1"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "mu" in out.stderr


@pytest.mark.parametrize("ctrl", [SuperTwisting(4.74, 11.0), FirstOrderSMC(1.1, hysteresis=1e-4)])
def test_three_state_fast_path_matches_generic_path(ctrl):
    """3-state loops take a scalar fast path; the same loop padded to 4 states by a cancelling
    pole-zero pair (s+2)/(s+2) takes the generic one: same chattering to 1e-8."""
    d = Disturbance(1.0, 10.0)
    lp3 = Loop.second_order_actuator(0.01)
    lp4 = Loop(TransferFunction((1.0, 2.0), (1.0, 2.0, 0.0)), lp3.actuator)
    assert realize(lp3).n == 3 and realize(lp4).n == 4
    r3, r4 = simulate_batch([lp3, lp4], [ctrl] * 2, [d] * 2, dt=2e-4, t_final=1.5)
    for k in ("amplitude", "frequency", "power", "first_harmonic"):
        a, b = getattr(r3, k), getattr(r4, k)
        assert abs(a - b) <= 1e-8 * abs(b), k
