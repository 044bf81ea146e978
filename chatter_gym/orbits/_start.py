r"""Where Newton on the relay's closed form starts without a guess: the describing-function balance.

The relay with hysteresis :math:`b \ge 0` and level :math:`M` balances where the Nyquist plot meets
:math:`-1/N`, the half-line :math:`\mathrm{Im} = -\pi b/(4M)`, :math:`\mathrm{Re} < 0` (the equation
of :class:`chatter_gym.hb.RelayWithHysteresis`; :math:`b = 0`: the phase crossovers). With
:math:`W = N_W/D_W` and :math:`x = \omega/\omega_0` that is the polynomial equation

.. math:: \mathrm{Im}\big(N_W(j\omega)\overline{D_W(j\omega)}\big) + \frac{\pi b}{4M}|D_W(j\omega)|^2 = 0,
          \qquad \mathrm{Re}\,W(j\omega) < 0,

whose positive real roots are every balance, however close together (the candidates of
``harmonic_balance``, :meth:`chatter_gym.hb.RelayWithHysteresis.balance_polynomial`; a grid can miss a
crossing next to a lightly damped resonance). Here they come from the companion matrix in numba,
with :math:`\omega_0` the geometric mean of the moduli of the nonzero poles and zeros (Vieta: no
roots needed), without ``harmonic_balance``'s polishing, stability test and result, which cost more
than the closed-form orbit itself. These frequencies are
only starts: every orbit comes from the closed form's Newton and its validity test
(:mod:`._relay`).

Where the compiled shooting (:mod:`._compiled.shooting`) starts for super-twisting: its describing-function
balance, in numba, and the quasi-linear state there.

For :math:`\rho = 1/2` the balance :math:`N(A, \omega) W(j\omega) = -1` with
:math:`N = c\,k_1 A^{-1/2} - j\,4k_2/(\pi A\omega)` (002 eqs. 11-14) is, with :math:`W = N_W/D_W`,
:math:`R + jI = N_W\overline{D_W}` and :math:`x = \omega/\omega_0`, the polynomial equation

.. math:: 4k_2 R^2 + c^2 k_1^2 \pi\,\omega\, I\, |N_W|^2 = 0, \qquad R < 0,\ I < 0,

and the amplitude is :math:`A = 4k_2|N_W|^2/(\pi\omega(-I))` (eq. 14): the equation of
:meth:`chatter_gym.hb.SuperTwistingDF.balance_polynomial`, so the candidates are those of
``harmonic_balance`` (tested), from the companion matrix as for the relay (above),
without its polishing, stability test and result. They are only starts: every orbit
comes from Newton on the kernel's flow map.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def _log_moduli(p):
    """(sum of log moduli, count) of the nonzero roots of p (highest power first), from its first
    and last nonzero coefficients."""
    last = p.size - 1
    while last > 0 and p[last] == 0.0:
        last -= 1
    if last == 0:
        return 0.0, 0
    return math.log(abs(p[last] / p[0])), last


@njit(cache=True, error_model="numpy")
def _jw_parts(p, w0):
    """Real and imaginary parts of p(j w0 x) as polynomials in x (highest power first)."""
    m = p.size
    re, im = np.zeros(m), np.zeros(m)
    for i in range(m):
        k = m - 1 - i
        c = p[i] * w0 ** k
        r = k % 4
        if r == 0:
            re[i] = c
        elif r == 1:
            im[i] = c
        elif r == 2:
            re[i] = -c
        else:
            im[i] = -c
    return re, im


@njit(cache=True, error_model="numpy")
def _padd(a, b):
    """a + b, both highest power first, aligned at the constant term."""
    if a.size < b.size:
        a, b = b, a
    out = a.copy()
    out[a.size - b.size:] += b
    return out


@njit(cache=True, error_model="numpy")
def horner(p, s):
    """p(s) for complex s (coefficients highest power first)."""
    acc = 0j
    for x in p:
        acc = acc * s + x
    return acc


@njit(cache=True, error_model="numpy")
def _real_w(num, den, w):
    s = 1j * w
    return (horner(num, s) / horner(den, s)).real


@njit(cache=True, error_model="numpy")
def positive_real_roots(P):
    """The positive real roots x of the polynomial P (highest power first; leading zeros and roots at
    0 dropped, scaled to a largest coefficient of 1), from the companion matrix. A double root splits
    ~sqrt(eps) off the axis, so the filter is loose: it can only add starts."""
    first, last = 0, P.size - 1
    while first < P.size and P[first] == 0.0:
        first += 1
    while last > first and P[last] == 0.0:
        last -= 1  # roots at x = 0
    out = np.empty(max(last - first, 0))
    if last - first < 1:
        return out
    P = P[first:last + 1] / np.max(np.abs(P[first:last + 1]))
    m = 0
    for x in np.roots(P.astype(np.complex128)):
        if x.real > 0 and abs(x.imag) <= 1e-5 * abs(x):
            out[m] = x.real
            m += 1
    return out[:m]


@njit(cache=True, error_model="numpy")
def balance_roots(num, den, c):
    """The frequencies of :func:`balance_frequencies` from W's coefficients, ``c = pi b / (4M)``."""
    sn, kn = _log_moduli(num)
    sd, kd = _log_moduli(den)
    w0 = math.exp((sn + sd) / (kn + kd)) if kn + kd > 0 else 1.0
    Nr, Ni = _jw_parts(num, w0)
    Dr, Di = _jw_parts(den, w0)
    P = _padd(np.convolve(Ni, Dr), -np.convolve(Nr, Di))
    if c != 0.0:
        P = _padd(P, c * _padd(np.convolve(Dr, Dr), np.convolve(Di, Di)))
    x = positive_real_roots(P)
    out = np.empty(x.size)
    m = 0
    for xi in x:
        if _real_w(num, den, w0 * xi) < 0:
            out[m] = w0 * xi
            m += 1
    return np.sort(out[:m])


def balance_frequencies(W, M: float, b: float) -> np.ndarray:
    """The frequencies (rad/s, ascending) where the describing function of the relay ``(M, b)``
    balances the loop ``W`` (a :class:`~chatter_gym.params.TransferFunction`)."""
    return balance_roots(np.asarray(W.num, dtype=float), np.asarray(W.den, dtype=float), math.pi * b / (4.0 * M))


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
    r"""The point ``y = (x, [v,] T)`` of :func:`chatter_gym.orbits._shooting.guess_from_hb` in the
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
