r"""The HB design for the env's own reward, read from env arguments.

The env rewards :math:`r = -w_A\ln(A/A_{ref}) - w_P\ln(P/P_{ref})`;
:func:`chatter_gym.hb.hb_predicted_reward` evaluates it on 000's closed forms (eqs. 12-14 for the
relay, 16-18 for the STA) and :func:`chatter_gym.hb.sta_hb_reward_c1` maximises it over
:math:`c_1 = k_1/\sqrt\Delta` at :math:`k_2 = 1.1\Delta` (condition-independent on this loop,
1.737 for :math:`w_A = w_P = 1`). This module reads the weights and the :math:`c_1` box from env
arguments: ``sta_hb_reward`` of :func:`baselines.policies.constant_baselines` and
:class:`baselines.model_based.HbRewardRulePolicy`.
"""

from __future__ import annotations

from collections.abc import Mapping

from chatter_gym.designs import K2_FACTOR
from chatter_gym.envs import EnvConfig
from chatter_gym.hb.reward import sta_hb_reward_c1

from .rollout import split_env_kwargs

__all__ = ["reward_weights", "sta_hb_reward_coefficient"]


def reward_weights(env_kwargs: Mapping | None = None) -> tuple[float, float]:
    """``(w_amplitude, w_power)`` of the env arguments (validated by :class:`EnvConfig`)."""
    kw, _ = split_env_kwargs({k: v for k, v in dict(env_kwargs or {}).items() if k not in ("controller", "actions")})
    cfg = EnvConfig(**kw)
    return cfg.w_amplitude, cfg.w_power


def sta_hb_reward_coefficient(env_kwargs: Mapping | None = None) -> float:
    """``sta_hb_reward``'s :math:`c_1` for the reward weights and the :math:`c_1` box of ``env_kwargs``."""
    kw, _ = split_env_kwargs({k: v for k, v in dict(env_kwargs or {}).items() if k not in ("controller", "actions")})
    cfg = EnvConfig(**kw)
    return sta_hb_reward_c1(cfg.w_amplitude, cfg.w_power, K2_FACTOR, tuple(cfg.c1_range))
