r"""Describing functions of the continuous sliding-mode controllers of ``boiko-fridman-2005``:
power-fractional and super-twisting (their harmonic-balance hooks included), and
:func:`describing_function`, the DF of any controller of :mod:`chatter_gym.params`.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import FirstOrderSMC, PowerFractional, SuperTwisting
from ..validation import check_positive
from .describing_functions import (CONSTANTS, DescribingFunction, IdealRelay, RelayWithHysteresis, Saturation, _amplitude,
                                   _frequency, power_constant)
from .polynomials import padd

__all__ = ["PowerFractionalDF", "SuperTwistingDF", "describing_function"]


class PowerFractionalDF(DescribingFunction):
    r"""Power-fractional :math:`u = \beta|\sigma|^\rho\mathrm{sign}\,\sigma` (002 eqs. 2, 3, 10):
    :math:`N(A) = c(\rho)\,\beta A^{\rho-1}`."""

    def __init__(self, beta: float = 1.0, rho: float = 1.0 / 3.0, constant: str = "exact"):
        self.beta = check_positive("beta", beta)
        self.c = power_constant(rho, constant)
        self.rho = float(rho)
        self.constant = constant

    def __call__(self, A, w=None):
        return self.c * self.beta * _amplitude(A) ** (self.rho - 1) + 0j  # eq. (3)

    def dA(self, A, w=None):
        return (self.rho - 1) * self.c * self.beta * _amplitude(A) ** (self.rho - 2) + 0j

    def gain_inverse(self, g: float) -> float:
        return (g / (self.c * self.beta)) ** (1.0 / (self.rho - 1))

    def waveform(self, A, w, psi):
        s = np.sin(psi)
        return self.beta * np.abs(A * s) ** self.rho * np.sign(s)


class SuperTwistingDF(DescribingFunction):
    r"""Super-twisting :math:`u = k_1|\sigma|^\rho\mathrm{sign}\,\sigma + v`, :math:`\dot v = k_2\,\mathrm{sign}\,\sigma`
    (002 eqs. 8, 11; 000 eq. 15):

    .. math:: N(A,\omega) = c(\rho)\,k_1 A^{\rho-1} - j\,\frac{4k_2}{\pi A\omega}
              = c(\rho)\,k_1 A^{\rho-1} + \frac{4k_2}{\pi A\,s}\Big|_{s=j\omega}.

    The second form is the analytic continuation used by the stability test (002 Prop. 2):
    :math:`\partial N/\partial s = -4k_2/(\pi A s^2) = 4k_2/(\pi A\omega^2)` at :math:`s=j\omega`,
    which is :math:`h_2` of 002 eq. (15), and :math:`h_1 = -\partial N/\partial A`.
    """

    frequency_dependent = True
    real = False

    def __init__(self, k1: float, k2: float, rho: float = 0.5, constant: str = "exact"):
        self.k1 = check_positive("k1", k1)
        self.k2 = check_positive("k2", k2)  # k2 = 0 is the power-fractional DF: use PowerFractionalDF
        self.c = power_constant(rho, constant)
        self.rho = float(rho)
        self.constant = constant

    def __call__(self, A, w=1.0):
        A, w = _amplitude(A), _frequency(w)
        return self.c * self.k1 * A ** (self.rho - 1) - 4j * self.k2 / (math.pi * A * w)  # eq. (11)

    def dA(self, A, w=1.0):
        A, w = _amplitude(A), _frequency(w)
        return (self.rho - 1) * self.c * self.k1 * A ** (self.rho - 2) + 4j * self.k2 / (math.pi * A * A * w)

    def dw(self, A, w=1.0):
        A, w = _amplitude(A), _frequency(w)
        return 4j * self.k2 / (math.pi * A * w * w) + 0 * A

    # ---- harmonic-balance hooks: N is complex and frequency dependent (002 eqs. 12-14)
    imag_boundary = True

    def balance_polynomial(self, R, I, Q, NN, w0):
        if abs(self.rho - 0.5) > 1e-15:
            return None
        t = np.convolve(np.convolve([self.c ** 2 * self.k1 ** 2 * math.pi * w0, 0.0], I), NN)
        return padd(4 * self.k2 * np.convolve(R, R), t)

    def reduced(self, Wj, w):
        V = 1.0 / Wj
        ok = (V.real < 0) & (V.imag > 0)
        # log of a_y from Im (eq. 14) minus log of a_y from Re: the log of eq. (13)'s ratio
        f = np.log(4 * self.k2 / (math.pi * w * V.imag)) - np.log(self.c * self.k1 / -V.real) / (1 - self.rho)
        return np.where(ok, f, np.nan)

    def amplitude_at(self, Wj, w):
        V = 1 / Wj
        return 4 * self.k2 / (math.pi * w * V.imag) if V.imag > 0 else None  # eq. (14)

    def no_solution_reason(self, relative_degree, crossings):
        need = " (002 Prop. 1 needs relative degree >= 2)" if relative_degree < 2 else ""
        return (f"Psi(Omega) = 0 (002 eq. 13) has no root with arg W in (-pi, -pi/2); relative degree "
                f"{relative_degree}{need}")

    def waveform(self, A, w, psi):
        s = np.sin(psi)
        p = np.mod(psi, 2 * math.pi)
        # zero-mean triangle wave v with dv/dpsi = (k2/w) sign(sin psi)
        v = self.k2 / w * np.where(p <= math.pi, p - math.pi / 2, 1.5 * math.pi - p)
        return self.k1 * np.abs(A * s) ** self.rho * np.sign(s) + v


def describing_function(controller, constant: str = "exact") -> DescribingFunction:
    """DF of a ``params`` controller: ``FirstOrderSMC`` -> ideal relay, relay with hysteresis or
    saturation; ``SuperTwisting`` -> ``SuperTwistingDF`` (``PowerFractionalDF`` when ``k2 = 0``);
    ``PowerFractional`` -> ``PowerFractionalDF``. A ``DescribingFunction`` is returned unchanged.
    ``constant`` is checked for every controller: the relays do not use it, but a wrong value is a
    mistake to report."""
    if constant not in CONSTANTS:
        raise ValueError(f"constant must be one of {CONSTANTS}, got {constant!r}")
    if isinstance(controller, DescribingFunction):
        return controller
    if isinstance(controller, FirstOrderSMC):
        if controller.hysteresis > 0:
            return RelayWithHysteresis(controller.M, controller.hysteresis)
        if controller.boundary_layer > 0:
            return Saturation(controller.M, controller.boundary_layer)
        return IdealRelay(controller.M)
    if isinstance(controller, SuperTwisting):
        if controller.k2 == 0:
            return PowerFractionalDF(controller.k1, controller.rho, constant)
        return SuperTwistingDF(controller.k1, controller.k2, controller.rho, constant)
    if isinstance(controller, PowerFractional):
        return PowerFractionalDF(controller.beta, controller.rho, constant)
    raise ValueError(f"controller must be FirstOrderSMC, SuperTwisting, PowerFractional or a "
                     f"DescribingFunction, got {controller!r}")
