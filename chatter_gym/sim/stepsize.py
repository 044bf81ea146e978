r"""The loop's time scales: the automatic step size (resolutions of the chattering period, the
relay's HB frequency, the fastest time constant and the disturbance period) and, for how long a
run from ``x0`` may take to settle, the slowest time scale (:func:`settling_time`)."""

from __future__ import annotations

import math

import numpy as np

from ..hb import IdealRelay, harmonic_balance
from ..params import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from ..validation import check_int

__all__ = ["phase_crossover", "fastest_time_constant", "gain_time_scale", "fastest_time_scale", "step_size",
           "chattering_period_estimate", "reach_times", "settling_time", "controller_time_scale",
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


#: Scan of :func:`reach_times`: t / (fastest time scale) from 1e-40 to 1e40, 20 points a decade.
_PER_DECADE = 20
_REACH_GRID = np.logspace(-40.0, 40.0, 80 * _PER_DECADE + 1)
#: A pole with |p| t < this, t the reach time, acts as an integrator over the motion (its decay
#: time, 1e20 s for 1/(s^2 + 1e-20 s), is no time scale of the run).
_INTEGRATOR_POLE = 1e-6


def _efforts(controller, sigma0: float, disturbance: Disturbance | None) -> tuple[float, float]:
    """(constant part, rate of the integral part) of the control at |sigma| = |sigma0|; a relay's
    constant part is what is left over the disturbance amplitude, when something is."""
    if isinstance(controller, FirstOrderSMC):
        alpha = disturbance.alpha if disturbance is not None else 0.0
        return (controller.M - alpha if controller.M > alpha else controller.M), 0.0
    if isinstance(controller, SuperTwisting):
        return controller.k1 * abs(sigma0) ** controller.rho, controller.k2
    if isinstance(controller, PowerFractional):
        return controller.beta * abs(sigma0) ** controller.rho, 0.0
    raise ValueError(f"controller must be FirstOrderSMC, SuperTwisting or PowerFractional, got {controller!r}")


def reach_times(loop: Loop, controller, sigma0: float = 1.0,
                disturbance: Disturbance | None = None) -> tuple[float, float]:
    r"""Times the control needs to move :math:`\sigma` by :math:`|\sigma_0|`: the first :math:`t` with
    :math:`|W(j/t)|\,P \ge |\sigma_0|` for the constant part :math:`P` of the control at
    :math:`|\sigma_0|` (``M``, :math:`k_1|\sigma_0|^\rho`), and with :math:`|W(j/t)|\,k_2 t \ge
    |\sigma_0|` for the integral part of the STA (``inf`` where none is found or the part is 0).

    :math:`|W(j/t)|` is the gain of the loop on the time scale :math:`t` (:math:`t` for the plant
    :math:`1/s`, whatever the actuator's :math:`\mu`), so this is the reaching time of the
    low-frequency model, for any plant: it does not scale with the chattering period.

    >>> from chatter_gym import FirstOrderSMC, Loop
    >>> t_p, t_i = reach_times(Loop.second_order_actuator(mu=1e-6), FirstOrderSMC(M=2.0))
    >>> print(f"{t_p:.2f} {t_i}")  # 1/s under u = -2: |sigma0| / M
    0.50 inf
    """
    P, rate = _efforts(controller, sigma0, disturbance)
    t = fastest_time_scale(loop) * _REACH_GRID
    with np.errstate(all="ignore"):  # |W| at the grid's far ends over- or underflows: no reach there
        g = np.abs(loop.W(1j / t))
        return _first_reach(t, g * P, abs(sigma0)), _first_reach(t, g * rate * t, abs(sigma0))


def _first_reach(t: np.ndarray, moved: np.ndarray, need: float) -> float:
    """First ``t`` where ``moved >= need``, interpolated in log-log between grid points (exact for a
    power law); ``inf`` if there is none, or if ``moved`` grows by less than 2 over the decade
    before it: a loop there acts as a static gain, its free response (the poles) moves sigma, and a
    crossing on that plateau (a relay of M = 1 on 1/(s+1): t = 1e8 s) means nothing."""
    ok = np.isfinite(moved) & (moved >= need) & (moved > 0)
    if not ok.any():
        return math.inf
    i = int(np.argmax(ok))
    if i < _PER_DECADE or not moved[i] >= 2 * moved[i - _PER_DECADE] > 0:
        return math.inf if i >= _PER_DECADE else float(t[i])
    a, b = math.log(moved[i - 1]), math.log(moved[i])
    frac = (math.log(need) - a) / (b - a) if b > a else 1.0
    return float(math.exp(math.log(t[i - 1]) + frac * (math.log(t[i]) - math.log(t[i - 1]))))


def controller_time_scale(loop: Loop, controller, sigma0: float = 1.0,
                          disturbance: Disturbance | None = None) -> float:
    r"""The shortest reach time (:func:`reach_times`) from :math:`\sigma_0`, ``inf`` without one:
    the time scale on which the control itself moves :math:`\sigma` at the start of a run. The
    STA on :math:`1/(10^{49}s + 1)` has :math:`3\cdot10^{24}` s, far below the lag's
    :math:`10^{49}` s that sets the automatic step (:func:`~chatter_gym.sim.budget.early_divergence_dt`).

    >>> from chatter_gym import Loop, SuperTwisting
    >>> f"{controller_time_scale(Loop.from_coefficients([1], [1e49, 1]), SuperTwisting(1.5, 1.1)):.2g}"
    '3e+24'
    """
    return float(min(reach_times(loop, controller, sigma0, disturbance)))


def settling_time(loop: Loop, controller, disturbance: Disturbance | None = None, sigma0: float = 1.0) -> float:
    r"""The slowest time scale of a run from :math:`\sigma_0`: the largest of the reach times
    (:func:`reach_times`), the decay (or growth) time :math:`1/|\mathrm{Re}\,p|` of each pole that
    is not an integrator over that motion (:math:`1/|p|` on the imaginary axis), and the
    disturbance period. :func:`~chatter_gym.sim.simulate` lets a run last a multiple of it
    before it gives up (the chattering period alone scales with the actuator, the transient
    from a fixed :math:`\sigma_0` does not).

    >>> import math
    >>> from chatter_gym import Loop, SuperTwisting
    >>> sta = SuperTwisting(k1=1.5, k2=1.1)
    >>> [round(settling_time(Loop.second_order_actuator(mu), sta), 2) for mu in (1e-2, 1e-6)]
    [0.95, 0.95]
    """
    t_reach = [t for t in reach_times(loop, controller, sigma0, disturbance) if math.isfinite(t)]
    t_r = max(t_reach, default=0.0)
    ref = max(t_r, fastest_time_scale(loop))
    scales = [t_r]
    for p in loop.W.poles():
        if abs(p) * ref >= _INTEGRATOR_POLE:
            scales.append(1.0 / abs(p.real) if p.real != 0 else 1.0 / abs(p))
    if disturbance is not None and disturbance.alpha > 0:
        scales.append(2 * math.pi / disturbance.Omega)
    return float(max(scales))
