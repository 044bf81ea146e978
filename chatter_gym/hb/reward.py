r"""The env's reward as harmonic balance predicts it, and the model-based design for it.

``Chattering-v0`` rewards :math:`r = -w_A\ln(A/A_{ref}) - w_P\ln(P/P_{ref})`. :func:`hb_predicted_reward`
evaluates it on 000's closed forms (eqs. 12-14 for the relay, 16-18 for the STA) with the env's
own references (:func:`~chatter_gym.hb.design_sta`); :func:`sta_hb_reward_c1` maximises it over
:math:`c_1 = k_1/\sqrt\Delta` at :math:`k_2 = 1.1\Delta` (``sta_hb_reward``; condition-independent
on this loop, 1.737 for :math:`w_A = w_P = 1`), and :func:`hb_reward_rule_picks_sta` is the family
choice of ``hb_reward_rule`` (000's :math:`\mu^*` construction with the reward in place of the
amplitude). One copy for the baselines (:mod:`baselines.model_based`) and the env's residual
actions (:class:`~chatter_gym.envs.residual.ResidualActionMap`), so both make the same choice.
"""

from __future__ import annotations

import math
from functools import lru_cache

from scipy.optimize import minimize_scalar

from ..designs import K2_FACTOR, M_FACTOR
from ..params import FirstOrderSMC, SuperTwisting
from .closed_form import fosmc_closed_form, sta_closed_form
from .design import design_sta

__all__ = ["hb_predicted_reward", "sta_hb_reward_c1", "hb_reward_rule_picks_sta"]


def hb_predicted_reward(controller: SuperTwisting | FirstOrderSMC, mu: float, Delta: float,
                        w_amplitude: float = 1.0, w_power: float = 1.0) -> float:
    r"""The env's reward as harmonic balance predicts it for ``controller`` at :math:`\mu`, :math:`\Delta`.

    :math:`A`, :math:`P` from 000 eqs. (12)-(14) (relay) or (16)-(18) (STA); the references as in
    the env (HB amplitude at the amplitude-optimal, HB power at the power-optimal STA, :math:`k_2 = 1.1\Delta`).
    """
    A_ref = design_sta(Delta, mu=mu, objective="amplitude").amplitude
    P_ref = design_sta(Delta, mu=mu, objective="power").power
    if isinstance(controller, SuperTwisting):
        p = sta_closed_form(controller.k1, controller.k2, mu)
    else:
        p = fosmc_closed_form(controller.M, mu)
    return -w_amplitude * math.log(p.amplitude / A_ref) - w_power * math.log(p.power / P_ref)


@lru_cache(maxsize=64)
def sta_hb_reward_c1(w_amplitude: float = 1.0, w_power: float = 1.0, c2: float = K2_FACTOR,
                     c1_range: tuple[float, float] = (0.5, 8.0)) -> float:
    r""":math:`c_1 = k_1/\sqrt\Delta` maximising the HB-predicted reward at :math:`k_2 = c_2\Delta`.

    Condition-independent on 000's loop (:math:`A\propto\mu^2\Delta`, :math:`P\propto\mu^2\Delta^2`
    at :math:`k_1 = c_1\sqrt\Delta`): solved at :math:`\mu = \Delta = 1` by a bounded scalar search
    over :math:`\ln c_1` in ``c1_range`` (the action box).

    Examples
    --------
    Equal weights give ``sta_hb_reward``'s :math:`k_1 = 1.737\sqrt\Delta`; one objective alone gives
    paper 000's amplitude- or power-optimal coefficient (Remarks 2-3 with the exact constant):

    >>> print(f"{sta_hb_reward_c1():.3f} {sta_hb_reward_c1(1.0, 0.0):.3f} {sta_hb_reward_c1(0.0, 1.0):.3f}")
    1.737 2.127 1.504
    """
    lo, hi = (math.log(float(v)) for v in c1_range)

    def cost(u: float) -> float:
        return -hb_predicted_reward(SuperTwisting(math.exp(u), c2), 1.0, 1.0, w_amplitude, w_power)

    r = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    return float(math.exp(r.x))


def hb_reward_rule_picks_sta(mu: float, delta: float, Delta: float, c1: float, w_amplitude: float = 1.0,
                             w_power: float = 1.0) -> bool:
    r"""Whether ``hb_reward_rule`` applies the STA :math:`(c_1\sqrt\Delta, 1.1\Delta)` at the condition:
    its HB-predicted reward is at least that of FOSMC :math:`M = 1.1\delta` (eq. 3)."""
    sta = hb_predicted_reward(SuperTwisting(c1 * math.sqrt(Delta), K2_FACTOR * Delta), mu, Delta, w_amplitude, w_power)
    fosmc = hb_predicted_reward(FirstOrderSMC(M_FACTOR * delta), mu, Delta, w_amplitude, w_power)
    return not fosmc > sta
