r"""State-space realisation of a :class:`~chatter_gym.params.Loop` and the automatic step size.

The loop ``u -> Ga(s) -> (+F) -> G(s) -> sigma`` is realised as

.. math::

    \dot X = A X + B_u u + B_F F, \quad \sigma = C X, \quad \bar u = C_u X + D_u u,

with :math:`X = [x_a; x_p]` (actuator states, then plant states), each block in controllable
canonical form (``scipy.signal.tf2ss``) and the whole balanced by a diagonal similarity
(``scipy.linalg.matrix_balance``): the companion form of :math:`(\mu s+1)^2` has entries
:math:`1/\mu^2`, and balancing keeps the state components of comparable size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from .params import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting

__all__ = ["Realization", "realize", "phase_crossover", "step_size", "chattering_period_estimate",
           "STEPS_PER_PERIOD", "STEPS_PER_TIME_CONSTANT", "STEPS_PER_DISTURBANCE_PERIOD"]

#: Default resolution; chosen so that halving dt moves amplitude, frequency and power by < 1e-4
#: on every table case of paper 000 (see tests/test_convergence.py).
STEPS_PER_PERIOD = 200
STEPS_PER_TIME_CONSTANT = 4
STEPS_PER_DISTURBANCE_PERIOD = 200


@dataclass(frozen=True)
class Realization:
    A: np.ndarray
    Bu: np.ndarray
    Bf: np.ndarray
    C: np.ndarray
    Cu: np.ndarray
    Du: float
    n_actuator: int
    n_plant: int
    T: np.ndarray  # balancing similarity: X_balanced = T^{-1} X_canonical

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def state_from_sigma(self, sigma0: float) -> np.ndarray:
        """Actuator at rest, plant state of least norm with output ``sigma0``."""
        Cp = self.C_canonical[self.n_actuator:]
        x = np.zeros(self.n)
        x[self.n_actuator:] = Cp * sigma0 / float(Cp @ Cp)
        return np.linalg.solve(self.T, x)

    @property
    def C_canonical(self) -> np.ndarray:
        return self.C @ np.linalg.inv(self.T)


def _ss(tf):
    A, B, C, D = signal.tf2ss(np.asarray(tf.num), np.asarray(tf.den))
    return (np.atleast_2d(A).astype(float), np.asarray(B, float).reshape(-1),
            np.asarray(C, float).reshape(-1), float(np.asarray(D).reshape(-1)[0]) if np.size(D) else 0.0)


def realize(loop: Loop) -> Realization:
    Aa, Ba, Ca, Da = _ss(loop.actuator)
    Ap, Bp, Cp, Dp = _ss(loop.plant)
    na = Ba.size if loop.actuator.order > 0 else 0
    np_ = Bp.size
    n = na + np_
    A = np.zeros((n, n))
    Bu = np.zeros(n)
    Bf = np.zeros(n)
    C = np.zeros(n)
    Cu = np.zeros(n)
    if na:
        A[:na, :na] = Aa.reshape(na, na)
        A[na:, :na] = np.outer(Bp, Ca)
        Bu[:na] = Ba
        Cu[:na] = Ca
    A[na:, na:] = Ap.reshape(np_, np_)
    Bu[na:] = Bp * Da
    Bf[na:] = Bp
    C[na:] = Cp
    _, (scale, _perm) = linalg.matrix_balance(A, permute=False, separate=True)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return Realization(Ti @ A @ T, Ti @ Bu, Ti @ Bf, C @ T, Cu @ T, Da, na, np_, T)


def phase_crossover(loop: Loop) -> float | None:
    r"""Lowest frequency where :math:`\arg W(j\omega) = -\pi` (the relay's chattering frequency by the
    describing function), or ``None`` if the phase never reaches :math:`-\pi`: the harmonic
    balance of an ideal relay, solved once in :mod:`chatter_gym.hb`."""
    from .hb import harmonic_balance  # the HB package imports only params: no cycle
    from .hb.describing_functions import IdealRelay

    sols = harmonic_balance(loop, IdealRelay(1.0)).solutions
    return min(s.frequency for s in sols) if sols else None


def fastest_time_constant(loop: Loop) -> float:
    p = np.abs(loop.W.poles())
    p = p[p > 0]
    return float(1.0 / p.max()) if p.size else math.inf


def chattering_period_estimate(loop: Loop) -> float:
    """Rough chattering period: 2 pi / phase crossover (an upper bound on the STA frequency,
    which lies below it, 002 Sec. III), else 2 pi times the fastest time constant."""
    wpi = phase_crossover(loop)
    if wpi is not None:
        return 2.0 * math.pi / wpi
    tau = fastest_time_constant(loop)
    return 2.0 * math.pi * (tau if math.isfinite(tau) else 1.0)


def step_size(loop: Loop, disturbance: Disturbance | None = None, steps_per_period: int = STEPS_PER_PERIOD) -> float:
    """Default step: the smallest of the estimated chattering period, the fastest time constant
    and the disturbance period, each divided by its resolution (all resolutions scale with
    ``steps_per_period`` / :data:`STEPS_PER_PERIOD`)."""
    if not (isinstance(steps_per_period, (int, np.integer)) and steps_per_period >= 4):
        raise ValueError(f"steps_per_period must be an integer >= 4, got {steps_per_period!r}")
    scale = steps_per_period / STEPS_PER_PERIOD
    h = chattering_period_estimate(loop) / steps_per_period
    tau = fastest_time_constant(loop)
    if math.isfinite(tau):
        h = min(h, tau / (STEPS_PER_TIME_CONSTANT * scale))
    if disturbance is not None and disturbance.alpha > 0:
        h = min(h, 2 * math.pi / disturbance.Omega / (STEPS_PER_DISTURBANCE_PERIOD * scale))
    return h


def controller_row(controller) -> np.ndarray:
    """Kernel parameter row [M, k1, k2, rho, b, eps, m_stretch] of a controller dataclass."""
    if isinstance(controller, FirstOrderSMC):
        return np.array([controller.M, 0.0, 0.0, 0.5, controller.hysteresis, controller.boundary_layer, 0.0])
    if isinstance(controller, SuperTwisting):
        return np.array([0.0, controller.k1, controller.k2, controller.rho, 0.0, 0.0, stretch_order(controller.rho)])
    if isinstance(controller, PowerFractional):
        return np.array([0.0, controller.beta, 0.0, controller.rho, 0.0, 0.0, stretch_order(controller.rho)])
    raise ValueError(f"controller must be FirstOrderSMC, SuperTwisting or PowerFractional, got {controller!r}")


def stretch_order(rho: float) -> int:
    r"""Order m of the stretch at events: with :math:`t - t_e \sim \theta^m`,
    :math:`|\sigma|^\rho \sim \theta^{m\rho}` is smooth when :math:`m\rho` is an integer."""
    for m in range(2, 13):
        if abs(m * rho - round(m * rho)) < 1e-9:
            return m
    return min(16, math.ceil(4.0 / rho))


def initial_mode(controller, sigma0: float) -> int:
    if isinstance(controller, FirstOrderSMC) and controller.boundary_layer > 0 and abs(sigma0) < controller.boundary_layer:
        return 0
    return 1 if sigma0 >= 0 else -1
