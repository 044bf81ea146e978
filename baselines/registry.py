"""The registry of baselines: every reference policy of ``Chattering-v0`` by name."""

from __future__ import annotations

from typing import Any

from .model_based import HbRewardRulePolicy
from .oracle import OraclePolicy
from .policies import CONSTANT_BASELINES, MuStarRulePolicy, Predictor, constant_baselines, rule_env_kwargs

__all__ = ["BASELINE_NAMES", "make_baselines"]

BASELINE_NAMES = CONSTANT_BASELINES + ("mu_star_rule", "hb_reward_rule", "oracle")


def make_baselines(env_kwargs: dict | None = None, *, oracle: bool = True, cache_dir=None,
                   **oracle_kwargs: Any) -> dict[str, Predictor]:
    """The baselines keyed by :data:`BASELINE_NAMES` (``oracle`` only if ``oracle``).

    ``env_kwargs`` are the env's arguments (``controller`` is ignored: each policy has its own
    family); ``cache_dir`` and ``oracle_kwargs`` go to :class:`baselines.oracle.OraclePolicy`."""
    out: dict[str, Predictor] = constant_baselines(env_kwargs)
    kw = rule_env_kwargs(env_kwargs)
    out["mu_star_rule"] = MuStarRulePolicy("mu_star_rule", "amplitude", kw)
    out["hb_reward_rule"] = HbRewardRulePolicy("hb_reward_rule", kw)  # the HB design for this reward
    if oracle:
        out["oracle"] = OraclePolicy(kw, cache_dir=cache_dir, **oracle_kwargs)
    return out
