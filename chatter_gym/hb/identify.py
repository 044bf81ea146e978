r"""Identification of the actuator time constant :math:`\mu` from measured chattering, by inverting HB.

Under known gains, the chattering frequency of paper 000's loop :math:`1/(s(\mu s+1)^2)` scales as
:math:`1/\mu` for either family, so one measured frequency gives :math:`\mu`:

.. math:: \text{STA (000 eq. 17): } \hat\mu = K_\omega(k_1, k_2)/\omega,\qquad
          \text{FOSMC: } \hat\mu = \kappa/\omega.

For the relay HB predicts :math:`\kappa = 1` (eq. 13); the exact relay orbit of the same loop
(:func:`~chatter_gym.hb.relay_orbits`) gives :math:`\kappa = 0.978`, which the simulation reproduces
to 4 digits, so the exact orbit is used (the describing function's 2.2 % error would bias
:math:`\hat\mu`). The frequency is used rather than the amplitude because it depends least on the
disturbance (under :math:`F` the amplitude grows well beyond HB's, the frequency much less). Without a measured
frequency (no oscillation) the amplitude is inverted (:math:`A = \mu^2K_A`, eq. 16, or
:math:`A = 2M\mu/\pi`, eq. 12).

Used by the ``hb_identify`` baseline (:mod:`baselines.identify`) and, as the base of residual
actions under the ``"measured"`` observation, by the env (:mod:`chatter_gym.envs.residual`): one
copy of the inversion for both.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..params import Loop, SuperTwisting
from .closed_form import sta_closed_form_arrays
from .describing_functions import power_constant
from .relay_orbit import relay_orbits

__all__ = ["relay_frequency_constant", "estimate_mu", "estimate_mu_rows"]


@lru_cache(maxsize=1)
def relay_frequency_constant() -> float:
    r""":math:`\kappa = \omega\mu` of the exact relay orbit on :math:`1/(s(\mu s+1)^2)` (independent of
    :math:`\mu` and :math:`M` by scaling)."""
    return float(relay_orbits(Loop.second_order_actuator(1.0), 1.0).predicted().frequency)


def estimate_mu(controller, frequency: float, amplitude: float) -> float | None:
    r""":math:`\hat\mu` from the measured ``frequency`` (else ``amplitude``) under ``controller``
    (a :class:`~chatter_gym.params.SuperTwisting` or :class:`~chatter_gym.params.FirstOrderSMC`);
    None if neither is a positive finite number.

    Examples
    --------
    The frequency of paper 000's Table II STA (70.711 at :math:`\mu = 0.01`, eq. 17) and that of the
    exact relay orbit (:math:`\kappa/\mu`, :math:`\kappa = 0.978`) both give back :math:`\mu`:

    >>> import math
    >>> from chatter_gym import FirstOrderSMC, SuperTwisting
    >>> print(f"{estimate_mu(SuperTwisting(2.127 * math.sqrt(10), 11.0), 70.711, math.nan):.5f}")
    0.01000
    >>> print(f"{relay_frequency_constant():.4f}", f"{estimate_mu(FirstOrderSMC(1.1), 97.80, math.nan):.5f}")
    0.9780 0.01000
    """
    sta = isinstance(controller, SuperTwisting)
    gains = (controller.k1, controller.k2, 1.0) if sta else (1.0, 1.0, controller.M)
    mu = float(estimate_mu_rows(sta, *gains, frequency, amplitude))
    return None if math.isnan(mu) else mu


def estimate_mu_rows(sta, k1, k2, M, frequency, amplitude) -> np.ndarray:
    r""":func:`estimate_mu` for arrays (broadcast): the STA :math:`(k_1, k_2)` where ``sta``, the relay of
    gain :math:`M` elsewhere (the other family's gains are not read); NaN where :func:`estimate_mu`
    gives None. The same bits element by element; the env's ``"measured"`` residual actions identify
    all sub-envs at once with it.

    >>> mu = estimate_mu_rows([True, False], 2.127 * math.sqrt(10), 11.0, 1.1, [70.711, 97.80], math.nan)
    >>> print(f"{mu[0]:.5f} {mu[1]:.5f}")
    0.01000 0.01000
    """
    sta = np.asarray(sta, dtype=bool)
    k1, k2, M = np.where(sta, k1, 1.0), np.where(sta, k2, 1.0), np.where(sta, 1.0, M)
    # at mu = 1: omega mu = K_w, A / mu^2 = K_A
    _, k_w, _, k_a, _ = sta_closed_form_arrays(k1, k2, 1.0, power_constant(0.5))
    k_w = np.where(sta, k_w, relay_frequency_constant())
    k_a = np.where(sta, k_a, 2.0 * M / math.pi)
    f, A = np.asarray(frequency, dtype=float), np.asarray(amplitude, dtype=float)
    by_f = np.isfinite(f) & (f > 0)
    by_A = np.isfinite(A) & (A > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        from_A = np.where(sta, np.sqrt(A / k_a), A / k_a)  # eq. (16), eq. (12)
        return np.where(by_f, k_w / f, np.where(by_A, from_A, np.nan))  # eq. (17) (STA), the exact relay orbit
