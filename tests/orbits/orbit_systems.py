"""Loops for the orbit tests: python-control's H_multiple and a loop with a fold of relay orbits."""

import math

import numpy as np

from chatter_gym.params import Loop


def pade(T: float, n: int):
    """(num, den) of the [n/n] Padé approximant of exp(-sT), as python-control's ``pade(T, n)``."""
    c = [math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(2 * n) * math.factorial(k)
                                                          * math.factorial(n - k)) for k in range(n + 1)]
    num = [c[k] * (-T) ** k for k in range(n + 1)][::-1]
    den = [c[k] * T ** k for k in range(n + 1)][::-1]
    return np.array(num), np.array(den)


def h_multiple() -> Loop:
    """``H_multiple = H_simple * pade(5, 4) * 4`` of python-control's ``descfcn_test.py``, with
    ``H_simple = 1/(s^3 + 2 s^2 + 2 s + 1)`` (see /work/shared/reports/python-control-crosscheck.md)."""
    pn, pd = pade(5.0, 4)
    return Loop.from_coefficients(4 * pn, np.polymul(pd, [1.0, 2.0, 2.0, 1.0]))


def fold_loop() -> Loop:
    r"""W = 1/((s+1)^2 (s^2 + 0.4 s + 1)): a type-0 lag whose Nyquist curve has a local minimum of
    Im W in the third quadrant (near w = 0.74), so the relay with hysteresis b (M = 1) has two
    symmetric orbits for b below b* ~ 1.4448 - a stable and an unstable one - that merge in a fold."""
    return Loop.from_coefficients([1.0], np.polymul([1.0, 2.0, 1.0], [1.0, 0.4, 1.0]))


def table_cases():
    """The paper-000 table cases of tests/sim/paper_cases.py (loaded by path: test folders are not packages)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("_paper_cases_for_orbits",
                                                  Path(__file__).resolve().parents[1] / "sim" / "paper_cases.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.table_cases()


def unstable_resonance_loop(a: float) -> Loop:
    r"""W = 1/(s^3 + a s^2 + 4.6 s - 2.7): an unstable real pole (s = 0.53 at a = 0.3) and a lightly
    damped pair near w = 2.1 whose damping is set by a. The relay (M = 1) chatters on a symmetric orbit
    that breaks its symmetry at a = 0.5693 (half-period multiplier -1: two asymmetric orbits, stable);
    STA (k1 = 9, k2 = 7.5) chatters near the pair's frequency, and a complex pair of multipliers leaves
    the unit circle at a = 0.2118 (Neimark-Sacker: the orbit hands its stability to a torus)."""
    return Loop.from_coefficients([1.0], [1.0, a, 4.6, -2.7])
