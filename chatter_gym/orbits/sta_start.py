r"""Where the compiled shooting (:mod:`.compiled`) starts for super-twisting: its describing-function
balance, in numba, and the quasi-linear state there.

For :math:`\rho = 1/2` the balance :math:`N(A, \omega) W(j\omega) = -1` with
:math:`N = c\,k_1 A^{-1/2} - j\,4k_2/(\pi A\omega)` (002 eqs. 11-14) is, with :math:`W = N_W/D_W`,
:math:`R + jI = N_W\overline{D_W}` and :math:`x = \omega/\omega_0`, the polynomial equation

.. math:: 4k_2 R^2 + c^2 k_1^2 \pi\,\omega\, I\, |N_W|^2 = 0, \qquad R < 0,\ I < 0,

and the amplitude is :math:`A = 4k_2|N_W|^2/(\pi\omega(-I))` (eq. 14): the equation of
:meth:`chatter_gym.hb.SuperTwistingDF.balance_polynomial`, so the candidates are those of
``harmonic_balance`` (tested), from the companion matrix as for the relay (:mod:`.relay_start`),
without its polishing, stability test and result (~0.4 ms). They are only starts: every orbit
comes from Newton on the kernel's flow map.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .relay_start import _jw_parts, _log_moduli, _padd, horner, positive_real_roots

__all__ = ["sta_balance", "quasi_linear_state"]


@njit(cache=True, error_model="numpy")
def sta_balance(num, den, k1, k2, c):
    """``(frequencies, amplitudes)`` (rad/s, ascending frequency) where the super-twisting DF with
    gains ``k1, k2`` and constant ``c = c(1/2)`` balances ``W = num/den`` (coefficients, highest power
    first)."""
    sn, kn = _log_moduli(num)
    sd, kd = _log_moduli(den)
    w0 = math.exp((sn + sd) / (kn + kd)) if kn + kd > 0 else 1.0
    Nr, Ni = _jw_parts(num, w0)
    Dr, Di = _jw_parts(den, w0)
    R = _padd(np.convolve(Nr, Dr), np.convolve(Ni, Di))
    I = _padd(np.convolve(Ni, Dr), -np.convolve(Nr, Di))
    NN = _padd(np.convolve(Nr, Nr), np.convolve(Ni, Ni))
    xI = np.append(np.convolve(I, NN), 0.0)  # times x
    P = _padd(4.0 * k2 * np.convolve(R, R), c * c * k1 * k1 * math.pi * w0 * xI)
    x = positive_real_roots(P)
    freq, amp = np.empty(x.size), np.empty(x.size)
    k = 0
    for xi in x:
        w = w0 * xi
        V = horner(den, 1j * w) / horner(num, 1j * w)  # 1 / W
        if V.real < 0 and V.imag > 0:
            freq[k], amp[k] = w, 4.0 * k2 / (math.pi * w * V.imag)
            k += 1
    order = np.argsort(freq[:k])
    return freq[:k][order], amp[:k][order]


@njit(cache=True, error_model="numpy")
def quasi_linear_state(A, Bu, C, amplitude, w, has_v):
    r"""The point ``y = (x, [v,] T)`` of :func:`chatter_gym.orbits.shooting.guess_from_hb` in the
    loop's own coordinates: :math:`\sigma \approx a\sin\omega t` at its maximum (mid-arc), where the
    integrator's triangle wave passes through 0."""
    n = A.shape[0]
    K = -A.astype(np.complex128)
    for i in range(n):
        K[i, i] += 1j * w
    r = np.linalg.solve(K, Bu.astype(np.complex128))
    xh = r * (-1j * amplitude / np.sum(C * r))
    y = np.zeros(n + int(has_v) + 1)
    for i in range(n):
        y[i] = (1j * xh[i]).real
    y[-1] = 2.0 * math.pi / w
    return y
