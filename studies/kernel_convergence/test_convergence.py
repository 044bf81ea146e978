"""The study's table, on a few of its columns: the relay is 4th order, the STA stays accurate, every
case measures its frequency at the env's step."""

import math

import pytest

from studies.kernel_convergence.convergence import CONTROLLERS, REFERENCE_STEPS, order, run_case


def test_order_of_neighbouring_errors():
    assert order([16.0, 1.0, 0.0]) == [4.0, pytest.approx(math.nan, nan_ok=True)]


@pytest.mark.parametrize("alpha", [0.0, 1.0])
def test_relay_rows_are_fourth_order(alpha):
    ctrl = CONTROLLERS["FOSMC, ideal relay (M = 1.2)"]
    ref = run_case(ctrl, alpha, REFERENCE_STEPS)[0]
    errors = [abs(run_case(ctrl, alpha, s)[0] - ref) for s in (64, 128, 256)]
    assert all(3.8 < p < 5.0 for p in order(errors)), errors  # 4.7, 4.5 undisturbed; 4.1, 4.1


def test_sta_at_the_env_step_is_accurate_to_1e3():
    ctrl = CONTROLLERS["STA (k1 = 6.7, k2 = 11), rho = 1/2"]
    ref = run_case(ctrl, 0.0, REFERENCE_STEPS)[1]
    assert abs(run_case(ctrl, 0.0, 32)[1] - ref) / ref < 1e-3


@pytest.mark.parametrize("alpha", [0.0, 1.0])
@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_frequency_at_the_env_step_is_accurate_to_1e3(name, alpha):
    """At 32 steps per period the frequency is within 1e-3 of the 8192-step run's (the table: 3.2e-6 to
    2.8e-4); at 16 within 2e-2 (the table: 1.2e-5 to 1.6e-2; the disturbed PFSM's was 37 % off, zero-length
    events counted as switches: the README)."""
    ctrl = CONTROLLERS[name]
    ref = run_case(ctrl, alpha, REFERENCE_STEPS)[2]
    assert abs(run_case(ctrl, alpha, 32)[2] - ref) / ref < 1e-3
    assert abs(run_case(ctrl, alpha, 16)[2] - ref) / ref < 2e-2
