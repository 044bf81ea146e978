r"""Frozen parameter types shared by the simulator, the harmonic-balance module and the env.

Every class validates its fields at construction and raises :class:`ValueError`
naming the offending parameter and its valid range, so that a bad value never
reaches a numba kernel (where it would surface as a silent NaN).

The loop (Fig. 1 of ``perez-ventura-fridman``, Fig. 2 of ``boiko-fridman-2005``)::

    u --> [actuator Ga(s)] --ubar--> (+) --> [plant G(s)] --> sigma
                                      ^
                                      F(t) = alpha sin(Omega t + phase)

and the controller closes ``u = controller(sigma)``.  ``W(s) = Ga(s) G(s)`` is the
linear part seen by the describing function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .designs import K2_FACTOR, LEVANT_C1, M_FACTOR
from .validation import COEFFICIENT_RANGE, SCALE_RANGE, check_coefficients, check_finite, check_positive
from .validation import coefficient_tuple as _as_coefficients

__all__ = [
    "TransferFunction",
    "Loop",
    "Disturbance",
    "FirstOrderSMC",
    "SuperTwisting",
    "PowerFractional",
    "Controller",
    "check_finite",
    "check_positive",
    "SCALE_RANGE",
    "COEFFICIENT_RANGE",
]


@dataclass(frozen=True)
class TransferFunction:
    r"""Rational transfer function :math:`N(s)/D(s)`, coefficients highest power first (as scipy.signal).

    Leading zeros are stripped. Only proper functions (``deg N <= deg D``) are accepted.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]

    def __post_init__(self) -> None:
        num = check_coefficients("num", self.num)
        den = check_coefficients("den", self.den)
        if len(num) > len(den):
            raise ValueError(
                f"transfer function must be proper (deg num <= deg den), got num degree "
                f"{len(num) - 1} > den degree {len(den) - 1}"
            )
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)

    @classmethod
    def from_any(cls, obj: Any, name: str = "system") -> TransferFunction:
        """Build from a ``TransferFunction``, a ``(num, den)`` pair, a scipy.signal LTI object
        or a python-control ``TransferFunction`` (duck-typed: no import of either library)."""
        if isinstance(obj, TransferFunction):
            return obj
        dt = getattr(obj, "dt", None)
        if dt is not None and dt is not False and not (isinstance(dt, (int, float)) and dt == 0):
            # python-control: dt=0 continuous, dt>0 or True discrete; scipy: dlti has dt, lti None
            raise ValueError(f"{name} must be a continuous-time system, got a discrete-time one (dt={dt!r}); "
                             "convert it first (e.g. with a continuous model of the plant)")
        if hasattr(obj, "to_tf") and not hasattr(obj, "num"):  # scipy StateSpace / ZerosPolesGain
            obj = obj.to_tf()
        num = getattr(obj, "num", None)
        den = getattr(obj, "den", None)
        if num is not None and den is not None:
            # python-control stores MIMO lists num[i][j]; scipy stores 1-D arrays
            if isinstance(num, (list, tuple)) and len(num) and isinstance(num[0], (list, tuple)):
                if len(num) != 1 or len(num[0]) != 1:
                    raise ValueError(f"{name} must be SISO")
                num, den = num[0][0], den[0][0]
            num = np.asarray(num)
            den = np.asarray(den)
            if num.ndim > 1:
                if num.shape[0] != 1:
                    raise ValueError(f"{name} must be SISO")
                num = num[0]
            if den.ndim > 1:
                den = den[0]
            return cls(tuple(num), tuple(den))
        if isinstance(obj, (tuple, list)) and len(obj) == 2:
            return cls(_as_coefficients(f"{name} num", obj[0]), _as_coefficients(f"{name} den", obj[1]))
        raise ValueError(f"{name} must be a TransferFunction, (num, den) pair or LTI object, got {obj!r}")

    @property
    def order(self) -> int:
        return len(self.den) - 1

    @property
    def relative_degree(self) -> int:
        return len(self.den) - len(self.num)

    @property
    def strictly_proper(self) -> bool:
        return self.relative_degree >= 1

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def __mul__(self, other: TransferFunction) -> TransferFunction:
        return TransferFunction(tuple(np.polymul(self.num, other.num)), tuple(np.polymul(self.den, other.den)))

    def poles(self) -> np.ndarray:
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        return np.roots(self.num) if len(self.num) > 1 else np.zeros(0)


#: The plant 1/s of the paper-000 loop (frozen: one shared instance).
_INTEGRATOR = TransferFunction((1.0,), (1.0, 0.0))


@dataclass(frozen=True)
class Loop:
    r"""Actuator-plant loop: the linear part of the closed loop.

    ``plant`` must be strictly proper (the sliding variable :math:`\sigma` is its output and has no
    direct feed-through), ``actuator`` proper. ``mu`` is set only for the loop of
    ``perez-ventura-fridman`` eq. (6), :math:`W(s) = 1/(s(\mu s+1)^2)`, built by
    :meth:`second_order_actuator`; closed-form results use it.
    """

    plant: TransferFunction
    actuator: TransferFunction = field(default_factory=lambda: TransferFunction((1.0,), (1.0,)))
    mu: float | None = None

    def __post_init__(self) -> None:
        plant = TransferFunction.from_any(self.plant, "plant")
        actuator = TransferFunction.from_any(self.actuator, "actuator")
        if not plant.strictly_proper:
            raise ValueError("plant must be strictly proper (deg num < deg den): sigma has no feed-through")
        object.__setattr__(self, "plant", plant)
        object.__setattr__(self, "actuator", actuator)
        if self.mu is not None:
            mu = check_positive("mu", self.mu)
            den = [d / actuator.num[0] for d in actuator.den]
            # np.allclose(den, ..., rtol=1e-12, atol=0) on scalars (loops are built at every env reset)
            if not (plant.num == (1.0,) and plant.den == (1.0, 0.0) and len(actuator.num) == 1 and len(den) == 3
                    and all(abs(d - e) <= 1e-12 * abs(e) for d, e in zip(den, (mu * mu, 2.0 * mu, 1.0)))):
                raise ValueError(f"mu={mu!r} names the paper-000 loop 1/(s (mu s + 1)^2) but the given plant and "
                                 "actuator are not that loop; build it with Loop.second_order_actuator(mu), or "
                                 "leave mu out")
            object.__setattr__(self, "mu", mu)

    @classmethod
    def second_order_actuator(cls, mu: float) -> Loop:
        r"""The loop of ``perez-ventura-fridman`` eqs. (1), (5): plant :math:`1/s`, actuator
        :math:`1/(\mu s+1)^2`, so :math:`W(s) = 1/(s(\mu s+1)^2)` (eq. 6)."""
        mu = check_positive("mu", mu)
        return cls(_INTEGRATOR, TransferFunction((1.0,), (mu * mu, 2.0 * mu, 1.0)), mu=mu)

    @classmethod
    def from_coefficients(cls, plant_num, plant_den, actuator_num=(1.0,), actuator_den=(1.0,)) -> Loop:
        """The loop of two coefficient lists each (highest power first); text is refused, not split."""
        return cls(TransferFunction(_as_coefficients("plant_num", plant_num), _as_coefficients("plant_den", plant_den)),
                   TransferFunction(_as_coefficients("actuator_num", actuator_num),
                                    _as_coefficients("actuator_den", actuator_den)))

    @cached_property
    def W(self) -> TransferFunction:
        """Open-loop linear part :math:`W(s) = G_a(s) G(s)` (the product is formed once per loop: harmonic
        balance, the step size and the realisation read it many times)."""
        return self.actuator * self.plant

    @property
    def relative_degree(self) -> int:
        return self.W.relative_degree


@dataclass(frozen=True)
class Disturbance:
    r"""Matched disturbance :math:`F(t) = \alpha \sin(\Omega t + \phi)` (eq. 2), entering at the plant input.

    Its designer's bounds are :math:`\delta = \alpha` and :math:`\Delta = \alpha\Omega` (eq. 2).
    """

    alpha: float = 0.0
    Omega: float = 1.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", check_positive("alpha", self.alpha, allow_zero=True))
        object.__setattr__(self, "Omega", check_positive("Omega", self.Omega))
        object.__setattr__(self, "phase", check_finite("phase", self.phase))

    @property
    def delta(self) -> float:
        return self.alpha

    @property
    def Delta(self) -> float:
        return self.alpha * self.Omega

    def __call__(self, t):
        return self.alpha * np.sin(self.Omega * t + self.phase)


def _check_rho(rho: Any) -> float:
    r = check_finite("rho", rho)
    if not 0.0 < r < 1.0:
        raise ValueError(f"rho must lie in the open interval (0, 1), got {rho!r}")
    return r


@dataclass(frozen=True)
class FirstOrderSMC:
    r"""First-order sliding-mode control (relay), eq. (3): :math:`u = -M\,\mathrm{sign}(\sigma)`.

    ``hysteresis`` :math:`b \ge 0`: the relay switches to :math:`-M` when :math:`\sigma` rises
    through :math:`+b` and to :math:`+M` when it falls through :math:`-b`.
    ``boundary_layer`` :math:`\varepsilon \ge 0`: the practitioner's saturation
    :math:`u = -M\,\mathrm{sat}(\sigma/\varepsilon)`. At most one of the two may be non-zero.
    """

    M: float
    hysteresis: float = 0.0
    boundary_layer: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "M", check_positive("M", self.M))
        object.__setattr__(self, "hysteresis", check_positive("hysteresis", self.hysteresis, allow_zero=True))
        object.__setattr__(self, "boundary_layer",
                           check_positive("boundary_layer", self.boundary_layer, allow_zero=True))
        if self.hysteresis > 0 and self.boundary_layer > 0:
            raise ValueError("hysteresis and boundary_layer cannot both be > 0")

    @classmethod
    def classical(cls, delta: float) -> FirstOrderSMC:
        """Gain of eq. (3): :math:`M = 1.1\\,\\delta`."""
        return cls(M_FACTOR * check_positive("delta", delta))


@dataclass(frozen=True)
class SuperTwisting:
    r"""Super-twisting algorithm, eq. (4):
    :math:`u = -k_1|\sigma|^{\rho}\mathrm{sign}(\sigma) + v`, :math:`\dot v = -k_2\,\mathrm{sign}(\sigma)`,
    :math:`\rho = 1/2` by default (``boiko-fridman-2005`` eq. (8) with :math:`\lambda = k_1`,
    :math:`\gamma = k_2`)."""

    k1: float
    k2: float
    rho: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "k1", check_positive("k1", self.k1))
        object.__setattr__(self, "k2", check_positive("k2", self.k2, allow_zero=True))
        object.__setattr__(self, "rho", _check_rho(self.rho))

    @classmethod
    def classical(cls, Delta: float) -> SuperTwisting:
        """Levant's gains, eq. (4): :math:`k_1 = 1.5\\sqrt{\\Delta}`, :math:`k_2 = 1.1\\Delta`."""
        Delta = check_positive("Delta", Delta)
        return cls(LEVANT_C1 * math.sqrt(Delta), K2_FACTOR * Delta)


@dataclass(frozen=True)
class PowerFractional:
    r"""Power-fractional sliding mode, ``boiko-fridman-2005`` eq. (2):
    :math:`u = -\beta|\sigma|^{\rho}\mathrm{sign}(\sigma)` with :math:`\rho = q/p \in (0, 1)`."""

    beta: float
    rho: float = 1.0 / 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "beta", check_positive("beta", self.beta))
        object.__setattr__(self, "rho", _check_rho(self.rho))


Controller = FirstOrderSMC | SuperTwisting | PowerFractional
