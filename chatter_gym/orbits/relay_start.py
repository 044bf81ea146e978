r"""Where Newton on the relay's closed form starts without a guess: the describing-function balance.

The relay with hysteresis :math:`b \ge 0` and level :math:`M` balances where the Nyquist plot meets
:math:`-1/N`, the half-line :math:`\mathrm{Im} = -\pi b/(4M)`, :math:`\mathrm{Re} < 0` (the equation
of :class:`chatter_gym.hb.RelayWithHysteresis`; :math:`b = 0`: the phase crossovers). Its
frequencies are found here by a scan of the scale-free function

.. math:: g(\omega) = \frac{\mathrm{Im}\,W(j\omega) + \pi b/(4M)}{|W(j\omega)| + \pi b/(4M)}
          \quad (\mathrm{Re}\,W(j\omega) < 0)

on a log grid, sign changes refined by bisection, all in numba: ``harmonic_balance``'s polynomial
roots and checks cost several times more than the closed-form orbit itself. The grid spans three
decades beyond Cauchy's bounds on the moduli of the poles and zeros of :math:`W`. These frequencies are
only starts: every orbit comes from the closed form's Newton and its validity test
(:mod:`.relay_exact`), and a crossing pair closer than the grid's spacing (a tangency) gives no start.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["balance_frequencies", "balance_scan", "PER_DECADE"]

#: grid points per decade of frequency
PER_DECADE = 48


@njit(cache=True, error_model="numpy")
def _root_bounds(p):
    """(lower, upper) bounds on the moduli of the nonzero roots of p (highest power first): Cauchy's
    bound on p and on its reversal. (inf, 0) for a constant."""
    last = p.size - 1
    while last > 0 and p[last] == 0.0:
        last -= 1  # roots at 0 do not bound anything
    if last == 0:
        return math.inf, 0.0
    hi, lo = 0.0, 0.0
    for i in range(1, last + 1):
        hi = max(hi, abs(p[i] / p[0]))
    for i in range(last):
        lo = max(lo, abs(p[i] / p[last]))
    return 1.0 / (1.0 + lo), 1.0 + hi


@njit(cache=True, error_model="numpy")
def _g(num, den, c, w):
    """(g(w), Re W(jw)) of the module docstring."""
    s = 1j * w
    a = 0j
    for x in num:
        a = a * s + x
    d = 0j
    for x in den:
        d = d * s + x
    W = a / d
    return (W.imag + c) / (abs(W) + c), W.real


@njit(cache=True, error_model="numpy")
def balance_scan(num, den, c, per_decade):
    """The frequencies of :func:`balance_frequencies` from W's coefficients, ``c = pi b / (4M)``."""
    lo_n, hi_n = _root_bounds(num)
    lo_d, hi_d = _root_bounds(den)
    lo, hi = min(lo_n, lo_d) * 1e-3, max(hi_n, hi_d) * 1e3
    n = max(2, int(math.ceil(math.log10(hi / lo) * per_decade)) + 1)
    ratio = (hi / lo) ** (1.0 / (n - 1))
    out = np.empty(n)
    m = 0
    w_a = lo
    g_a, re_a = _g(num, den, c, w_a)
    for _ in range(1, n):
        w_b = w_a * ratio
        g_b, re_b = _g(num, den, c, w_b)
        if re_a < 0.0 and re_b < 0.0 and g_a * g_b <= 0.0:
            a, b, ga = w_a, w_b, g_a  # bisection in log w, to the last bits
            for _ in range(60):
                mid = math.sqrt(a * b)
                gm, rm = _g(num, den, c, mid)
                if not rm < 0.0:
                    break
                if ga * gm <= 0.0:
                    b = mid
                else:
                    a, ga = mid, gm
                if b - a <= 1e-15 * b:
                    break
            out[m] = math.sqrt(a * b)
            m += 1
        w_a, g_a, re_a = w_b, g_b, re_b
    return out[:m]


def balance_frequencies(W, M: float, b: float) -> np.ndarray:
    """The frequencies (rad/s, ascending) where the describing function of the relay ``(M, b)``
    balances the loop ``W`` (a :class:`~chatter_gym.params.TransferFunction`)."""
    return balance_scan(np.asarray(W.num, dtype=float), np.asarray(W.den, dtype=float), math.pi * b / (4.0 * M),
                 PER_DECADE)
