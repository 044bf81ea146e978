r"""``hb_identify``: model-based adaptation when the actuator time constant :math:`\mu` is unknown.

With ``observation="measured"`` the policy sees the last interval's amplitude :math:`A`, chattering
frequency :math:`\omega` and power, the action it applied, and the bounds :math:`\delta`,
:math:`\Delta`. Every step it inverts the model's frequency prediction for the gains it applied
(:func:`chatter_gym.hb.identify.estimate_mu`: 000 eq. 17 for STA, the exact relay orbit for FOSMC;
the amplitude where no frequency is measured), and applies
:class:`~baselines.model_based.HbRewardRulePolicy` at :math:`\hat\mu`. With neither a frequency nor
an amplitude, the estimate is the geometric centre of ``mu_range``.

The env's residual actions under the ``"measured"`` observation (``ChatteringMeasuredResidual-v0``)
are corrections of this policy: the zero action applies its design (tests/envs/test_env_measured_residual.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from chatter_gym.envs import EnvConfig, unsquash_log
from chatter_gym.envs.registration import MEASURED_ENV_KWARGS
from chatter_gym.hb.identify import estimate_mu

from .model_based import HbRewardRulePolicy
from .rollout import split_env_kwargs

__all__ = ["HbIdentifyPolicy"]


class HbIdentifyPolicy:
    """Estimate :math:`\\mu` from the last interval, then apply ``hb_reward_rule`` (module docstring).

    Parameters
    ----------
    env_kwargs : mapping, optional
        The env's arguments on top of those ``ChatteringMeasured-v0`` is registered with
        (:data:`chatter_gym.envs.registration.MEASURED_ENV_KWARGS`); ``observation="measured"`` and
        ``controller="hybrid"`` are forced. The action box and reward weights are taken from them.
    """

    observation = "measured"
    controller = "hybrid"

    def __init__(self, name: str = "hb_identify", env_kwargs: Mapping | None = None):
        kw, _ = split_env_kwargs({**MEASURED_ENV_KWARGS, **dict(env_kwargs or {})})
        kw.update(observation="measured", controller="hybrid", actions="absolute")
        self.cfg = EnvConfig(**kw)
        self.name = str(name)
        self.action_map = self.cfg.action_map
        self.rule = HbRewardRulePolicy("hb_reward_rule", {k: v for k, v in kw.items() if k != "controller"})
        lo, hi = self.cfg.mu_range
        self.mu_fallback = math.sqrt(lo * hi)
        self.last_estimates: np.ndarray | None = None

    def decode(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Measured A, omega, P, the applied action and delta, Delta of a batch of observations."""
        d = self.action_map.dim
        if obs.shape[-1] != 5 + d:
            raise ValueError(f"observation: a 'measured' hybrid observation has {5 + d} entries, got {obs.shape[-1]}")
        return {"amplitude": unsquash_log(obs[:, 0], "amplitude"), "frequency": _frequency(obs[:, 1]),
                "action": obs[:, 3:3 + d], "delta": unsquash_log(obs[:, 3 + d], "delta"),
                "Delta": unsquash_log(obs[:, 4 + d], "Delta")}

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        m = self.decode(np.atleast_2d(obs))
        acts, mus = [], []
        for i in range(len(m["delta"])):
            delta, Delta = float(m["delta"][i]), float(m["Delta"][i])
            applied = self.action_map.action_to_gains(m["action"][i], delta, Delta)
            mu = estimate_mu(applied, float(m["frequency"][i]), float(m["amplitude"][i])) or self.mu_fallback
            mus.append(mu)
            acts.append(self.action_map.gains_to_action(self.rule.gains(mu, delta, Delta), delta, Delta))
        self.last_estimates = np.array(mus)
        a = np.stack(acts)
        return (a[0] if single else a), state

    def __repr__(self) -> str:
        return f"HbIdentifyPolicy(name={self.name!r})"


def _frequency(o: np.ndarray) -> np.ndarray:
    """Decoded frequency; the observation -1 is "no oscillation" (frequency 0)."""
    f = unsquash_log(o, "frequency")
    return np.where(np.asarray(o) <= -1.0 + 1e-6, 0.0, f)
