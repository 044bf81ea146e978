r"""The automatic step size: resolutions of the chattering period (the relay's HB frequency), the
fastest time constant and the disturbance period."""

from __future__ import annotations

import math

import numpy as np

from ..hb import IdealRelay, harmonic_balance
from ..params import Disturbance, Loop
from ..validation import check_int

__all__ = ["phase_crossover", "fastest_time_constant", "gain_time_scale", "fastest_time_scale", "step_size",
           "chattering_period_estimate",
           "STEPS_PER_PERIOD", "STEPS_PER_TIME_CONSTANT", "STEPS_PER_DISTURBANCE_PERIOD"]

#: Default resolution; chosen so that halving dt moves amplitude, frequency and power by < 1e-4
#: on every table case of paper 000 (see tests/sim/test_sim_convergence.py).
STEPS_PER_PERIOD = 200
STEPS_PER_TIME_CONSTANT = 4
STEPS_PER_DISTURBANCE_PERIOD = 200


def phase_crossover(loop: Loop) -> float | None:
    r"""Lowest frequency where :math:`\arg W(j\omega) = -\pi` (the relay's chattering frequency by the
    describing function), or ``None`` if the phase never reaches :math:`-\pi`: the harmonic
    balance of an ideal relay, solved once in :mod:`chatter_gym.hb`."""
    sols = harmonic_balance(loop, IdealRelay(1.0)).solutions
    return min(s.frequency for s in sols) if sols else None


def fastest_time_constant(loop: Loop) -> float:
    p = np.abs(loop.W.poles())
    p = p[p > 0]
    return float(1.0 / p.max()) if p.size else math.inf


def gain_time_scale(loop: Loop) -> float:
    r"""Time scale of the high-frequency gain: :math:`W(s) \approx K/s^r` for large :math:`s` has
    :math:`(1/K)^{1/r}` (a unit input moves the output by one unit in that time). It is the only
    scale of a loop without poles away from 0, such as :math:`1000/s`, and it bounds a
    near-singular one such as :math:`1/(s^2 + 10^{-20}s)`, whose pole time constant is absurd."""
    W = loop.W
    K = abs(W.num[0] / W.den[0])
    return float((1.0 / K) ** (1.0 / W.relative_degree)) if W.relative_degree >= 1 else math.inf


def fastest_time_scale(loop: Loop) -> float:
    """The shorter of the fastest pole time constant and the high-frequency-gain time scale."""
    return min(fastest_time_constant(loop), gain_time_scale(loop))


def chattering_period_estimate(loop: Loop) -> float:
    """Rough chattering period: 2 pi / phase crossover (an upper bound on the STA frequency,
    which lies below it, 002 Sec. III), else 2 pi times the fastest time scale
    (:func:`fastest_time_scale`); the run's own measurement then checks it (``chatter_gym.sim.budget``)."""
    wpi = phase_crossover(loop)
    if wpi is not None:
        return 2.0 * math.pi / wpi
    tau = fastest_time_scale(loop)
    return 2.0 * math.pi * (tau if math.isfinite(tau) else 1.0)


def step_size(loop: Loop, disturbance: Disturbance | None = None, steps_per_period: int = STEPS_PER_PERIOD, *,
              period_estimate: float | None = None) -> float:
    """Default step: the smallest of the estimated chattering period, the fastest time constant
    and the disturbance period, each divided by its resolution (all resolutions scale with
    ``steps_per_period`` / :data:`STEPS_PER_PERIOD`). ``period_estimate``: the value of
    :func:`chattering_period_estimate` if the caller has it already (it solves a harmonic balance)."""
    check_int("steps_per_period", steps_per_period, 4)
    scale = steps_per_period / STEPS_PER_PERIOD
    est = chattering_period_estimate(loop) if period_estimate is None else float(period_estimate)
    h = est / steps_per_period
    tau = fastest_time_scale(loop)
    if math.isfinite(tau):
        h = min(h, tau / (STEPS_PER_TIME_CONSTANT * scale))
    if disturbance is not None and disturbance.alpha > 0:
        h = min(h, 2 * math.pi / disturbance.Omega / (STEPS_PER_DISTURBANCE_PERIOD * scale))
    return h
