r"""Closed-form harmonic balance for paper 000's loop :math:`W(s) = 1/(s(\mu s+1)^2)` (eq. 6).

Splitting eq. (8) into real and imaginary parts gives, for the relay (eqs. 12-14),

.. math:: A = \frac{2M\mu}{\pi},\quad \omega = \frac{1}{\mu},\quad P = \frac{2M^2}{\pi^2},

and for the super-twisting algorithm with :math:`a = (c\,k_1)^2`, :math:`S = a + 16k_2/\pi`
(eqs. 16-18; :math:`c = c(1/2)`, 1.1128 in the paper),

.. math:: A = \mu^2 K_A,\ K_A = \Big(\frac{S}{2\sqrt a}\Big)^2,\quad
          \omega = \frac{K_\omega}{\mu},\ K_\omega = \sqrt{a/S},\quad
          P = \frac{\mu^2}{32}\frac{S^3}{a}.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..params import check_positive
from .describing_functions import power_constant

__all__ = ["ClosedForm", "fosmc_closed_form", "fosmc_closed_form_arrays", "sta_closed_form", "sta_closed_form_arrays"]


@dataclass(frozen=True)
class ClosedForm:
    amplitude: float
    frequency: float
    power: float
    K_A: float | None = None
    K_omega: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def fosmc_closed_form(M: float, mu: float) -> ClosedForm:
    """Relay on :math:`1/(s(\\mu s+1)^2)`: 000 eqs. (12)-(14).

    Examples
    --------
    FOSMC with :math:`M = 1.1\\delta`, :math:`\\delta = 1`, :math:`\\mu = 0.01`: :math:`A = 2M\\mu/\\pi`,
    :math:`\\omega = 1/\\mu`, :math:`P = 2M^2/\\pi^2`:

    >>> cf = fosmc_closed_form(M=1.1, mu=0.01)
    >>> print(f"{cf.amplitude:.4g} {cf.frequency:.4g} {cf.power:.4g}")
    0.007003 100 0.2452
    """
    M, mu = check_positive("M", M), check_positive("mu", mu)
    return ClosedForm(*fosmc_closed_form_arrays(M, mu))


def fosmc_closed_form_arrays(M, mu) -> tuple:
    """:func:`fosmc_closed_form`'s formulas, elementwise on numbers or arrays (unchecked: the
    callers check): ``(amplitude, frequency, power)``."""
    return (2 * M * mu / math.pi,   # eq. (12)
            1 / mu,                 # eq. (13)
            2 * M * M / math.pi ** 2)   # eq. (14)


def sta_closed_form(k1: float, k2: float, mu: float, constant: str = "exact") -> ClosedForm:
    """Super-twisting (rho = 1/2) on :math:`1/(s(\\mu s+1)^2)`: 000 eqs. (16)-(18).

    Examples
    --------
    Remark 2's gains :math:`k_1 = 2.127\\sqrt\\Delta`, :math:`k_2 = 1.1\\Delta` with :math:`\\Delta = 1` and
    the paper's constant: :math:`A = 5.6023\\Delta\\mu^2`, :math:`\\omega = 1/(\\mu\\sqrt2)`,
    :math:`P = 7.8464\\Delta^2\\mu^2`:

    >>> cf = sta_closed_form(k1=2.127, k2=1.1, mu=1.0, constant="paper")
    >>> print(f"{cf.K_A:.5g} {cf.K_omega:.4f} {cf.power:.5g}")
    5.6023 0.7071 7.8464
    """
    k1, k2, mu = check_positive("k1", k1), check_positive("k2", k2), check_positive("mu", mu)
    return ClosedForm(*(float(x) for x in sta_closed_form_arrays(k1, k2, mu, power_constant(0.5, constant))))


def sta_closed_form_arrays(k1, k2, mu, c: float) -> tuple:
    """:func:`sta_closed_form`'s formulas, elementwise on numbers or arrays (unchecked: the callers
    check), with :math:`c = c(1/2)` given: ``(amplitude, frequency, power, K_A, K_omega)``.

    Products and ``sqrt`` only (no ``**``, which numpy and Python round differently), so a number
    and an array element give the same bits; :func:`~chatter_gym.hb.design_sta_predictions` (the
    env's references, one call per reset) relies on it.

    >>> import numpy as np
    >>> A, w, P, K_A, K_w = sta_closed_form_arrays(np.array([2.127, 1.504]), 1.1, 1.0, 1.1128)
    >>> print(np.round(K_A, 4), np.round(P, 4))
    [5.6023 6.3025] [7.8464 6.6203]
    """
    a = (c * k1) * (c * k1)
    S = a + 16 * k2 / math.pi
    h = 0.5 * S / np.sqrt(a)
    K_A = h * h                                  # eq. (16)
    K_w = np.sqrt(a / S)                         # eq. (17)
    return mu * mu * K_A, K_w / mu, mu * mu / 32 * (S * S * S) / a, K_A, K_w  # eq. (18): P
