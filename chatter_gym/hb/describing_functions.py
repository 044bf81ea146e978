r"""Describing functions (DFs) of the sliding-mode nonlinearities, and :func:`describing_function`,
the DF of any controller of :mod:`chatter_gym.params`.

Modelled in form on python-control's ``control/descfcn.py`` (one class per nonlinearity, called
as ``N(A, w)``), but each class here also gives the derivatives needed for the stability test and
a ``numerical`` first-harmonic projection used by the tests. Convention of ``boiko-fridman-2005``
(paper 002): for the input :math:`\sigma = A\sin\psi`, :math:`\psi = \omega t`,

.. math:: N(A,\omega) = \frac{1}{\pi A}\int_0^{2\pi} u(\psi)\,(\sin\psi + j\cos\psi)\,d\psi,

where :math:`u` is the controller output *without* the feedback minus sign (002, after eq. 3).

The Gamma-function constant :math:`c(\rho) = 2\Gamma(\rho/2+1)/(\sqrt\pi\,\Gamma(\rho/2+3/2))`
(002 eqs. 3, 10) is selectable: ``constant="exact"`` (the default: it is the true first harmonic,
and it is what a simulation agrees with) or ``constant="paper"``, the rounded values the papers
print and use for all their printed numbers (1.1128 for :math:`\rho=1/2`, 1.159 for
:math:`\rho=1/3`; other :math:`\rho` fall back to the exact value since no paper prints one).

The classes: :class:`IdealRelay`, :class:`RelayWithHysteresis` and :class:`Saturation` (FOSMC and
its two regularisations), :class:`PowerFractionalDF` and :class:`SuperTwistingDF` (the continuous
controllers of 002). Each one also carries the hooks through which
:func:`~chatter_gym.hb.solver.harmonic_balance` reduces its balance to one real equation.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from scipy import integrate
from scipy.optimize import brentq

from ..params import FirstOrderSMC, PowerFractional, SuperTwisting
from ..validation import check_finite, check_positive, real_array
from .polynomials import padd

__all__ = ["DescribingFunction", "IdealRelay", "RelayWithHysteresis", "Saturation", "PowerFractionalDF",
           "SuperTwistingDF", "describing_function", "power_constant", "PAPER_CONSTANTS", "CONSTANTS"]

CONSTANTS = ("exact", "paper")
PAPER_CONSTANTS = {0.5: 1.1128, 1.0 / 3.0: 1.159}  # 002 eq. (9) / 000 eq. (15); 002 eq. (4)


def power_constant(rho: float, constant: str = "exact") -> float:
    r"""The constant :math:`c(\rho) = \frac{2\Gamma(\rho/2+1)}{\sqrt\pi\,\Gamma(\rho/2+3/2)}` of 002 eq. (10).

    ``constant="paper"`` returns the printed value where a paper prints one (see module docstring).

    Examples
    --------
    >>> print(f"{power_constant(0.5):.5f}", power_constant(0.5, "paper"))  # 002 eq. (9): 1.1128
    1.11284 1.1128
    >>> print(f"{power_constant(1 / 3):.4f}", power_constant(1 / 3, "paper"))  # 002 eq. (4): 1.159
    1.1596 1.159
    """
    if constant not in CONSTANTS:
        raise ValueError(f"constant must be one of {CONSTANTS}, got {constant!r}")
    rho = check_finite("rho", rho)
    if not 0.0 < rho < 1.0:
        raise ValueError(f"rho must lie in the open interval (0, 1), got {rho!r}")
    if constant == "paper":
        for r, c in PAPER_CONSTANTS.items():
            if abs(rho - r) < 1e-12:
                return c
    return 2.0 * math.gamma(rho / 2 + 1.0) / (math.sqrt(math.pi) * math.gamma(rho / 2 + 1.5))  # eq. (10)


def _amplitude(A, lower: float = 0.0, what: str = "A"):
    A = real_array(what, A)
    if not np.all(np.isfinite(A)) or np.any(A <= lower):
        shown = A.item() if A.ndim == 0 else A  # a 0-d array prints rounded: show the float in full
        raise ValueError(f"{what} must be finite and > {lower!r}, got {shown!r}")
    return A


def _frequency(w):
    w = real_array("w", w)
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError(f"w must be finite and > 0, got {w.item() if w.ndim == 0 else w!r}")
    return w


class DescribingFunction(ABC):
    r"""Base class. Subclasses give :math:`N(A,\omega)`, :math:`\partial N/\partial A`,
    :math:`\partial N/\partial\omega` and the waveform :math:`u(\psi)` for :meth:`numerical`.

    ``frequency_dependent`` and ``real`` tell the solver which reduction of
    :math:`N W(j\omega) = -1` to a real equation in :math:`\omega` applies.

    Examples
    --------
    :meth:`numerical` projects the waveform on its first harmonic by quadrature, the reference
    every closed form is tested against:

    >>> df = SuperTwistingDF(k1=2.0, k2=1.0)
    >>> for N in (df(0.1, 10.0), df.numerical(0.1, 10.0)):
    ...     print(f"{N.real:.6f} {N.imag:.6f}")
    7.038192 -1.273240
    7.038192 -1.273240
    """

    frequency_dependent = False
    real = True
    min_amplitude = 0.0  # DF defined for A > min_amplitude

    @abstractmethod
    def __call__(self, A, w=None): ...

    @abstractmethod
    def dA(self, A, w=None): ...

    def dw(self, A, w=None):
        r""":math:`\partial N/\partial\omega` (zero for amplitude-only DFs)."""
        return np.zeros_like(np.asarray(A, dtype=float) * 1.0 + 0j)

    def ds(self, A, w):
        r"""Derivative w.r.t. the complex frequency :math:`s = j\omega` (analytic continuation):
        :math:`\partial N/\partial s = -j\,\partial N/\partial\omega`."""
        return -1j * self.dw(A, w)

    @abstractmethod
    def waveform(self, A, w, psi): ...

    def breakpoints(self, A):
        """Phases in (0, 2 pi) where the waveform or a derivative is discontinuous (for quadrature)."""
        return [math.pi]

    def numerical(self, A: float, w: float = 1.0) -> complex:
        """First-harmonic projection of :meth:`waveform` by adaptive quadrature (test reference)."""
        A = float(_amplitude(A, self.min_amplitude))
        w = float(_frequency(w))
        pts = sorted({0.0, 2 * math.pi, *[p % (2 * math.pi) for p in self.breakpoints(A)]})
        re = im = 0.0
        for a, b in zip(pts[:-1], pts[1:]):
            opts = dict(epsabs=1e-13, epsrel=1e-12, limit=200)
            re += integrate.quad(lambda p: self.waveform(A, w, p) * math.sin(p), a, b, **opts)[0]
            im += integrate.quad(lambda p: self.waveform(A, w, p) * math.cos(p), a, b, **opts)[0]
        return complex(re, im) / (math.pi * A)

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({fields})"

    # ---- harmonic-balance hooks (:mod:`chatter_gym.hb.solver`). Defaults: a real N(A), whose
    # balance N W(jw) = -1 is Im W = 0 with Re W < 0 and N(A) = 1/|W|.
    #: Im W also bounds the admissible region (besides Re W < 0)
    imag_boundary = False

    def balance_polynomial(self, R, I, Q, NN, w0):
        """Polynomial in x = w/w0 whose positive roots contain every solution (None: no
        polynomial form); R, I, Q, NN: Re(N conj D), Im(N conj D), |D|^2, |N|^2 of W = N/D."""
        return I

    def reduced(self, Wj, w):
        """Scale-free real function of w whose zeros are the solutions (NaN where inadmissible)."""
        return np.where(Wj.real < 0, Wj.imag / np.abs(Wj), np.nan)

    def amplitude_at(self, Wj: complex, w: float):
        """The amplitude balancing W(jw) = Wj (Re Wj < 0), or None."""
        return self.gain_inverse(1.0 / abs(Wj))

    def no_solution_reason(self, relative_degree: int, crossings) -> str | None:
        """Why there is no solution, if this DF knows better than the generic reason."""
        return None

    def exact_relay(self):
        """(M, b) of the relay whose exact orbit ``method="exact"`` computes, or None."""
        return None


class IdealRelay(DescribingFunction):
    r"""Ideal relay :math:`u = M\,\mathrm{sign}\,\sigma`: :math:`N(A) = 4M/(\pi A)` (000 eq. 11).

    Examples
    --------
    At paper 000's relay amplitude :math:`A = 2M\mu/\pi` (eq. 12) the gain is :math:`2/\mu`, the
    inverse of :math:`-W(j/\mu) = \mu/2` for :math:`W = 1/(s(\mu s+1)^2)`:

    >>> import math
    >>> N = IdealRelay(M=1.1)
    >>> print(f"{N(2 * 1.1 * 0.01 / math.pi).real:.6g}")
    200
    """

    def __init__(self, M: float = 1.0):
        self.M = check_positive("M", M)

    def __call__(self, A, w=None):
        return 4 * self.M / (math.pi * _amplitude(A)) + 0j  # eq. (11)

    def dA(self, A, w=None):
        return -4 * self.M / (math.pi * _amplitude(A) ** 2) + 0j

    def exact_relay(self):
        return self.M, 0.0

    def gain_inverse(self, g: float) -> float:
        """Amplitude with :math:`N(A) = g`."""
        return 4 * self.M / (math.pi * g)

    def waveform(self, A, w, psi):
        return self.M * np.sign(np.sin(psi))


class RelayWithHysteresis(DescribingFunction):
    r"""Relay with hysteresis half-width :math:`b` (switches to :math:`+M` when :math:`\sigma` rises
    through :math:`b`), for :math:`A > b`:

    .. math:: N(A) = \frac{4M}{\pi A}\Big(\sqrt{1-(b/A)^2} - j\,\frac{b}{A}\Big),\qquad
              -\frac{1}{N} = -\frac{\pi}{4M}\Big(\sqrt{A^2-b^2} + j\,b\Big),

    so :math:`-1/N` is the horizontal half-line :math:`\mathrm{Im} = -\pi b/(4M)`.

    Examples
    --------
    >>> import math
    >>> N = RelayWithHysteresis(M=1.0, b=0.1)
    >>> print(f"{(-1 / N(0.5)).imag:.6f} {-math.pi * 0.1 / 4:.6f}")
    -0.078540 -0.078540
    """

    real = False

    def __init__(self, M: float = 1.0, b: float = 0.0):
        self.M = check_positive("M", M)
        self.b = check_positive("b", b, allow_zero=True)
        self.min_amplitude = self.b

    def __call__(self, A, w=None):
        A = _amplitude(A, self.b)
        r = self.b / A
        return 4 * self.M / (math.pi * A) * (np.sqrt(1 - r * r) - 1j * r)

    def dA(self, A, w=None):
        # d/dA [4M/pi (sqrt(A^2-b^2) - j b) / A^2]
        A = _amplitude(A, self.b)
        q = np.sqrt(A * A - self.b ** 2)
        return 4 * self.M / math.pi * ((A / q) / A ** 2 - 2 * (q - 1j * self.b) / A ** 3)

    def waveform(self, A, w, psi):
        pb = math.asin(self.b / A)
        p = np.mod(psi, 2 * math.pi)
        return np.where((p > pb) & (p < math.pi + pb), self.M, -self.M)

    def breakpoints(self, A):
        pb = math.asin(self.b / A)
        return [pb, math.pi + pb, math.pi]

    # -1/N is the half-line Im = -pi b/(4M): the balance meets it where Im W = -c
    def balance_polynomial(self, R, I, Q, NN, w0):
        return padd(I, math.pi * self.b / (4 * self.M) * Q)

    def reduced(self, Wj, w):
        c = math.pi * self.b / (4 * self.M)
        return np.where(Wj.real < 0, (Wj.imag + c) / (np.abs(Wj) + c), np.nan)

    def amplitude_at(self, Wj, w):
        return math.hypot(4 * self.M * Wj.real / math.pi, self.b)

    def no_solution_reason(self, relative_degree, crossings):
        if self.b > 0:
            return f"W(jw) never meets the line Im = -pi b/(4M) with Re W < 0 (relative degree {relative_degree})"
        return None

    def exact_relay(self):
        return self.M, self.b


class Saturation(DescribingFunction):
    r"""Boundary layer :math:`u = M\,\mathrm{sat}(\sigma/\varepsilon)`, slope :math:`k = M/\varepsilon`:

    .. math:: N(A) = k \ (A \le \varepsilon), \qquad
              N(A) = \frac{2k}{\pi}\Big(\arcsin r + r\sqrt{1-r^2}\Big),\ r = \varepsilon/A \ (A > \varepsilon).

    Examples
    --------
    The slope :math:`k = 4` inside the layer; far outside it the ideal relay's :math:`4M/(\pi A)`:

    >>> N = Saturation(M=2.0, eps=0.5)
    >>> print(f"{N(0.25).real:.6g} {N(1e6).real * 1e6:.6f}")
    4 2.546479
    """

    def __init__(self, M: float = 1.0, eps: float = 1.0):
        self.M = check_positive("M", M)
        self.eps = check_positive("eps", eps)

    def __call__(self, A, w=None):
        A = _amplitude(A)
        r = np.minimum(self.eps / A, 1.0)
        return 2 * self.M / (math.pi * self.eps) * (np.arcsin(r) + r * np.sqrt(1 - r * r)) + 0j

    def dA(self, A, w=None):
        # d/dr [asin r + r sqrt(1-r^2)] = 2 sqrt(1-r^2), dr/dA = -eps/A^2; zero in the linear zone
        A = _amplitude(A)
        r = np.minimum(self.eps / A, 1.0)
        return -4 * self.M / (math.pi * self.eps) * np.sqrt(1 - r * r) * self.eps / A ** 2 + 0j

    def gain_inverse(self, g: float) -> float:
        """Amplitude :math:`A > \\varepsilon` with :math:`N(A) = g`, for :math:`0 < g < k`
        (:math:`N` decreases strictly there and :math:`N(A) < 4M/(\\pi A)`)."""
        k = self.M / self.eps
        if not 0 < g < k:
            raise ValueError(f"g must lie in (0, M/eps = {k:g}), got {g!r}")
        relay = 4 * self.M / (math.pi * g)  # the ideal-relay amplitude bounds A from above
        hi = relay * (1 + 1e-6)
        f = lambda A: float(self(A).real) - g  # noqa: E731
        if f(hi) >= 0:  # eps/A below ~1e-8: N equals the relay DF to machine precision
            return relay
        return brentq(f, self.eps, hi, xtol=1e-300, rtol=1e-15, maxiter=200)

    def waveform(self, A, w, psi):
        return self.M * np.clip(A * np.sin(psi) / self.eps, -1.0, 1.0)

    def amplitude_at(self, Wj, w):
        g = 1.0 / abs(Wj)
        if g >= self.M / self.eps:
            return None  # k |W| <= 1: the loop is stable in the linear zone at this crossover
        return self.gain_inverse(g)

    def no_solution_reason(self, relative_degree, crossings):
        if crossings:
            return "every phase crossover has (M/eps)|W(jw)| <= 1: the loop is stable in the linear zone"
        return None

    def breakpoints(self, A):
        if A <= self.eps:
            return [math.pi]
        p = math.asin(self.eps / A)
        return [p, math.pi - p, math.pi, math.pi + p, 2 * math.pi - p]


class PowerFractionalDF(DescribingFunction):
    r"""Power-fractional :math:`u = \beta|\sigma|^\rho\mathrm{sign}\,\sigma` (002 eqs. 2, 3, 10):
    :math:`N(A) = c(\rho)\,\beta A^{\rho-1}`.

    Examples
    --------
    >>> df = PowerFractionalDF(beta=1.0, rho=1 / 3)
    >>> print(f"{df(1.0).real:.6f} {df.numerical(1.0).real:.6f}")  # c(1/3), closed form and quadrature
    1.159595 1.159595
    """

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

    Examples
    --------
    Paper 000's Table II loop (:math:`\Delta = 10`, :math:`k_1 = 2.127\sqrt\Delta`, :math:`k_2 = 1.1\Delta`,
    :math:`\mu = 0.01`) at its HB solution :math:`A = 5.602\cdot10^{-3}`, :math:`\omega = 70.71`:
    :math:`N(A,\omega)\,W(j\omega) = -1`.

    >>> import math
    >>> df = SuperTwistingDF(k1=2.127 * math.sqrt(10), k2=11.0)
    >>> A, w, mu = 0.005602254, 70.712076, 0.01
    >>> NW = df(A, w) / (1j * w * (1j * mu * w + 1) ** 2)
    >>> print(f"{NW.real:.6f} {abs(NW.imag):.6f}")
    -1.000000 0.000000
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
    mistake to report.

    Examples
    --------
    >>> from chatter_gym import FirstOrderSMC, SuperTwisting
    >>> describing_function(FirstOrderSMC(M=1.1, hysteresis=0.01))
    RelayWithHysteresis(M=1.1, b=0.01, min_amplitude=0.01)
    >>> df = describing_function(SuperTwisting(k1=1.5, k2=1.1), constant="paper")
    >>> print(type(df).__name__, df.c)
    SuperTwistingDF 1.1128
    """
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
