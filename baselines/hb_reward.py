r"""The env's reward as harmonic balance predicts it, and the STA gain that maximises it (issue 10).

The env rewards :math:`r = -w_A\ln(A/A_{ref}) - w_P\ln(P/P_{ref})`. :func:`hb_predicted_reward`
evaluates it on 000's closed forms (eqs. 12-14 for the relay, 16-18 for the STA) with the env's
own references; :func:`sta_hb_reward_c1` maximises it over :math:`c_1 = k_1/\sqrt\Delta` at
:math:`k_2 = 1.1\Delta`: ``sta_hb_reward`` of :func:`baselines.policies.constant_baselines`
(condition-independent on this loop, 1.737 for :math:`w_A = w_P = 1`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache

from scipy.optimize import minimize_scalar

from chatter_gym.designs import K2_FACTOR
from chatter_gym.envs import EnvConfig
from chatter_gym.hb import design_sta, fosmc_closed_form, sta_closed_form
from chatter_gym.params import FirstOrderSMC, SuperTwisting

from .rollout import split_env_kwargs

__all__ = ["reward_weights", "hb_predicted_reward", "sta_hb_reward_c1", "sta_hb_reward_coefficient"]


def reward_weights(env_kwargs: Mapping | None = None) -> tuple[float, float]:
    """``(w_amplitude, w_power)`` of the env arguments (validated by :class:`EnvConfig`)."""
    kw, _ = split_env_kwargs({k: v for k, v in dict(env_kwargs or {}).items() if k != "controller"})
    cfg = EnvConfig(**kw)
    return cfg.w_amplitude, cfg.w_power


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

    Condition-independent on 000's loop (module docstring): solved at :math:`\mu = \Delta = 1`
    by a bounded scalar search over :math:`\ln c_1` in ``c1_range`` (the action box)."""
    lo, hi = (math.log(float(v)) for v in c1_range)

    def cost(u: float) -> float:
        return -hb_predicted_reward(SuperTwisting(math.exp(u), c2), 1.0, 1.0, w_amplitude, w_power)

    r = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    return float(math.exp(r.x))


def sta_hb_reward_coefficient(env_kwargs: Mapping | None = None) -> float:
    """``sta_hb_reward``'s :math:`c_1` for the reward weights and the :math:`c_1` box of ``env_kwargs``."""
    kw, _ = split_env_kwargs({k: v for k, v in dict(env_kwargs or {}).items() if k != "controller"})
    cfg = EnvConfig(**kw)
    return sta_hb_reward_c1(cfg.w_amplitude, cfg.w_power, K2_FACTOR, tuple(cfg.c1_range))
