r"""Model-based designs for the env's own objective: the HB-predicted reward.

The env rewards :math:`r = -w_A\ln(A/A_{ref}) - w_P\ln(P/P_{ref})`. Paper 000 designs the STA for
*amplitude* (Remark 2) or for *power* (Remark 3), and its :math:`\mu^*` rule (Remark 5) picks the
family by amplitude alone. A model-based design that optimises the same objective as the reward is:

* ``sta_hb_reward`` (:mod:`baselines.hb_reward`, a constant baseline): :math:`k_2 = 1.1\Delta` and
  the :math:`k_1` that maximises the HB-predicted reward (000 eqs. 16-18 for :math:`A`, :math:`P`;
  :math:`A_{ref}`, :math:`P_{ref}` as the env computes them, :func:`chatter_gym.hb.design_sta`). On
  000's loop :math:`A\propto\mu^2\Delta`, :math:`P\propto\mu^2\Delta^2` at :math:`k_1 = c_1\sqrt\Delta`,
  so the predicted reward, and the optimal :math:`c_1`, do not depend on the condition (1.737 for
  :math:`w_A = w_P`).
* ``hb_reward_rule``: FOSMC (:math:`M = 1.1\delta`, eq. 3) if its predicted reward (eqs. 12-14)
  exceeds that of ``sta_hb_reward``, else ``sta_hb_reward``: 000's :math:`\mu^*` construction with
  the reward in place of the amplitude. Its switch sits at a fixed :math:`\mu\Delta/\delta`
  (:meth:`HbRewardRulePolicy.mu_star`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from scipy.optimize import brentq

from chatter_gym.designs import K2_FACTOR, M_FACTOR
from chatter_gym.hb.reward import hb_predicted_reward, hb_reward_rule_picks_sta
from chatter_gym.params import FirstOrderSMC, SuperTwisting

from .hb_reward import reward_weights, sta_hb_reward_coefficient
from .policies import ConstantActionPolicy, GainRulePolicy, action_map_for

__all__ = ["HbRewardRulePolicy"]


class HbRewardRulePolicy(GainRulePolicy):
    r"""``hb_reward_rule``: the family with the larger HB-predicted reward, FOSMC :math:`M = 1.1\delta`
    or ``sta_hb_reward`` (module docstring); constant on a pinned condition (``for_condition``)."""

    needs_conditions = True

    def __init__(self, name: str = "hb_reward_rule", env_kwargs: Mapping | None = None):
        super().__init__(name, "hybrid", env_kwargs)
        self._env_kwargs = {k: v for k, v in dict(env_kwargs or {}).items() if k != "controller"}
        self.weights = reward_weights(self._env_kwargs)
        self.c1 = sta_hb_reward_coefficient(self._env_kwargs)

    def predicted_rewards(self, mu: float, delta: float, Delta: float) -> dict[str, float]:
        """HB-predicted reward of each family's design at the condition."""
        sta = SuperTwisting(self.c1 * math.sqrt(Delta), K2_FACTOR * Delta)
        return {"sta": hb_predicted_reward(sta, mu, Delta, *self.weights),
                "fosmc": hb_predicted_reward(FirstOrderSMC(M_FACTOR * delta), mu, Delta, *self.weights)}

    def gains(self, mu, delta, Delta):
        # the same choice as the env's residual actions make (chatter_gym.hb.reward)
        if not hb_reward_rule_picks_sta(mu, delta, Delta, self.c1, *self.weights):
            return FirstOrderSMC(M_FACTOR * delta)
        return SuperTwisting(self.c1 * math.sqrt(Delta), K2_FACTOR * Delta)

    def mu_star(self, delta: float, Delta: float) -> float:
        r"""The :math:`\mu` above which the rule picks FOSMC (a root in :math:`\ln\mu`; scales as
        :math:`\delta/\Delta`, like 000's eq. 32)."""
        def diff(u: float) -> float:
            r = self.predicted_rewards(math.exp(u), delta, Delta)
            return r["fosmc"] - r["sta"]

        base = math.log(delta / Delta)
        return math.exp(brentq(diff, base - 20.0, base + 20.0, xtol=1e-12))

    def for_condition(self, condition: Mapping, **evaluation: Any) -> ConstantActionPolicy:
        """The rule's choice at ``condition`` as a constant policy of the chosen family."""
        alpha = float(condition.get("alpha", 1.0))
        mu, delta, Delta = float(condition["mu"]), alpha, alpha * float(condition["Omega"])
        g = self.gains(mu, delta, Delta)
        family = "sta" if isinstance(g, SuperTwisting) else "fosmc"
        amap = action_map_for(family, self._env_kwargs)
        return ConstantActionPolicy(self.name, family, amap.gains_to_action(g, delta, Delta))
