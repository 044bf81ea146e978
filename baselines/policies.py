r"""Reference gain schedules for ``Chattering-v0`` with stable-baselines3's predictor interface.

Every policy maps an observation to an action through the env's own gains-to-action map
(:meth:`~chatter_gym.envs.ActionMap.gains_to_action`), so it sees the same action box as an agent.
The rules are paper 000's (``perez-ventura-fridman``):

============================  ========  =====================================================
key                           family    gains
============================  ========  =====================================================
``sta_classical``             sta       Levant, eq. (4): :math:`k_1 = 1.5\sqrt\Delta,\ k_2 = 1.1\Delta`
``sta_hb_amplitude``          sta       Remark 2: :math:`k_1 = 2.127\sqrt\Delta,\ k_2 = 1.1\Delta`
``sta_hb_power``              sta       Remark 3: :math:`k_1 = 1.504\sqrt\Delta,\ k_2 = 1.1\Delta`
``fosmc``                     fosmc     eq. (3): :math:`M = 1.1\delta`
``mu_star_rule``              hybrid    Remarks 5-6: FOSMC if :math:`\mu > \mu^*`, else the HB STA
``sta_hb_reward``             sta       :mod:`baselines.hb_reward`: HB-predicted reward optimum, :math:`k_2 = 1.1\Delta`
``hb_reward_rule``            hybrid    :mod:`baselines.model_based`: family of larger HB-predicted reward
``oracle``                    hybrid    :mod:`baselines.oracle` (simulation-optimal constant gains)
============================  ========  =====================================================

The coefficients 1.5, 1.1, 2.127, 1.504 are the paper's (rounded) *design rules* and define the
baselines; ``tests/baselines/test_baselines_rules.py`` checks them against :func:`chatter_gym.hb.design_sta`.
:math:`\mu^*` is computed by :func:`chatter_gym.hb.critical_mu` for the gains in use.

Observations. With ``observation="full"`` the condition is decoded from the observation
(:func:`~chatter_gym.envs.unsquash_log`). With ``"measured"`` it is not observable: call
:meth:`GainRulePolicy.set_conditions` first (``evaluate_policies`` does). The constant-coefficient
rules (all but ``mu_star_rule`` and ``oracle``) give the same action at every condition, so they
also work with ``"measured"`` and no conditions set.

Per-condition protocol. A policy whose action is constant on a pinned condition may define
``for_condition(condition) -> Predictor``; :func:`baselines.evaluate.evaluate_policies` then runs
the returned constant policy in *its* family (``mu_star_rule`` that picks FOSMC is scored in the
``fosmc`` env, exactly as the ``fosmc`` baseline). In any other use (e.g. SB3's
``evaluate_policy`` on a ``hybrid`` env) the policy acts in its declared family.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from chatter_gym.designs import HB_AMPLITUDE_C1, HB_POWER_C1, K2_FACTOR, LEVANT_C1, M_FACTOR
from chatter_gym.envs import ActionMap, EnvConfig, unsquash_log
from chatter_gym.hb import critical_mu
from chatter_gym.params import FirstOrderSMC, SuperTwisting

from .hb_reward import sta_hb_reward_coefficient
from .rollout import split_env_kwargs

__all__ = ["Predictor", "GainRulePolicy", "StaPolicy", "FosmcPolicy", "MuStarRulePolicy", "ConstantActionPolicy",
           "CONSTANT_BASELINES", "constant_baselines"]

#: The rules whose action does not depend on the condition (:func:`constant_baselines`).
CONSTANT_BASELINES = ("sta_classical", "sta_hb_amplitude", "sta_hb_power", "fosmc", "sta_hb_reward")
#: Used when a constant-coefficient rule acts without a known condition (the action does not depend on it).
_NOMINAL = (1e-2, 1.0, 1.0)


@runtime_checkable
class Predictor(Protocol):
    """SB3's predictor interface (``BasePolicy.predict`` / ``BaseAlgorithm.predict``)."""

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True): ...


def action_map_for(controller: str, env_kwargs: Mapping | None = None) -> ActionMap:
    """The :class:`ActionMap` of family ``controller`` with the gain ranges of ``env_kwargs``."""
    kw = {k: v for k, v in (env_kwargs or {}).items() if k in ("c1_range", "c2_range", "m_range")}
    return ActionMap(controller, **kw)


def decode_conditions(obs) -> np.ndarray:
    """``(n, 3)`` array of (mu, delta, Delta) from ``"full"`` observations ``(3,)`` or ``(n, 3)``."""
    o = np.atleast_2d(np.asarray(obs, dtype=float))
    if o.shape[-1] != 3:
        raise ValueError(f"obs: a 'full' observation has 3 entries, got shape {np.shape(obs)}")
    return np.stack([unsquash_log(o[:, 0], "mu"), unsquash_log(o[:, 1], "delta"),
                     unsquash_log(o[:, 2], "Delta")], axis=-1)


def _condition_triple(c: Mapping) -> tuple[float, float, float]:
    alpha = float(c.get("alpha", 1.0))
    return float(c["mu"]), alpha, alpha * float(c["Omega"])


class GainRulePolicy:
    """A policy that applies ``gains(mu, delta, Delta)`` through the env's action map.

    Parameters
    ----------
    name : str
    controller : {"sta", "fosmc", "hybrid"}
        Env family the actions are for.
    env_kwargs : mapping, optional
        Arguments of the env (``observation``, ``c1_range``, ``c2_range``, ``m_range`` are used).
    """

    #: False for rules whose action is the same at every condition (no conditions needed).
    needs_conditions = False

    def __init__(self, name: str, controller: str, env_kwargs: Mapping | None = None):
        kw, _ = split_env_kwargs(env_kwargs)  # max_episode_steps is not an EnvConfig argument
        cfg = EnvConfig(**{**kw, "controller": controller, "actions": "absolute"})
        self.name, self.controller = str(name), controller
        self.observation = cfg.observation
        self.obs_dim = cfg.obs_dim
        self.action_map = cfg.action_map
        self._conditions: np.ndarray | None = None

    def gains(self, mu: float, delta: float, Delta: float) -> SuperTwisting | FirstOrderSMC:
        """The controller this rule applies at the condition (override)."""
        raise NotImplementedError

    def set_conditions(self, conditions) -> None:
        """Tell the policy the condition(s) (for ``"measured"`` observations).

        ``conditions``: a mapping with ``mu``, ``Omega`` (and ``alpha``, default 1), a sequence of
        them (one per env of a batch), or None to forget them."""
        if conditions is None:
            self._conditions = None
            return
        seq = [conditions] if isinstance(conditions, Mapping) else list(conditions)
        try:
            self._conditions = np.array([_condition_triple(c) for c in seq], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"conditions must be mappings with keys mu, Omega (alpha), got {conditions!r}") from None

    def _batch_conditions(self, obs: np.ndarray) -> np.ndarray:
        n = obs.shape[0]
        if self.observation == "full" and obs.shape[1] in (3, self.obs_dim):
            return decode_conditions(obs[:, :3])  # (mu, delta, Delta) lead; critic_phase entries follow
        if self._conditions is not None:
            if len(self._conditions) not in (1, n):
                raise ValueError(f"conditions: {len(self._conditions)} set for a batch of {n} observations")
            return np.broadcast_to(self._conditions, (n, 3))
        if self.needs_conditions:
            raise ValueError(f"{self.name}: the condition is not observable with observation="
                             f"{self.observation!r}; call set_conditions(...) first")
        return np.broadcast_to(np.array(_NOMINAL), (n, 3))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions for one observation ``(obs_dim,)`` or a batch ``(n_envs, obs_dim)``; ``state`` is passed through."""
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        conds = self._batch_conditions(obs)
        acts = np.stack([self.action_map.gains_to_action(self.gains(*row), row[1], row[2]) for row in conds])
        return (acts[0] if single else acts), state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, controller={self.controller!r})"


class StaPolicy(GainRulePolicy):
    r"""STA with :math:`k_1 = c_1\sqrt\Delta`, :math:`k_2 = c_2\Delta` (constant coefficients)."""

    def __init__(self, name: str, c1: float, c2: float = K2_FACTOR, env_kwargs: Mapping | None = None):
        super().__init__(name, "sta", env_kwargs)
        if not (math.isfinite(c1) and c1 > 0):
            raise ValueError(f"c1 must be finite and > 0, got {c1!r}")
        if not (math.isfinite(c2) and c2 > 0):
            raise ValueError(f"c2 must be finite and > 0, got {c2!r}")
        self.c1, self.c2 = float(c1), float(c2)

    def gains(self, mu, delta, Delta):
        return SuperTwisting(self.c1 * math.sqrt(Delta), self.c2 * Delta)


class FosmcPolicy(GainRulePolicy):
    r"""FOSMC with :math:`M = m\,\delta` (000 eq. 3 with ``m = 1.1``)."""

    def __init__(self, name: str = "fosmc", m: float = M_FACTOR, env_kwargs: Mapping | None = None):
        super().__init__(name, "fosmc", env_kwargs)
        if not (math.isfinite(m) and m > 0):
            raise ValueError(f"m must be finite and > 0, got {m!r}")
        self.m = float(m)

    def gains(self, mu, delta, Delta):
        return FirstOrderSMC(self.m * delta)


class MuStarRulePolicy(GainRulePolicy):
    r"""000 Remarks 5-6: FOSMC (:math:`M = 1.1\delta`) when :math:`\mu > \mu^*`, else the HB STA.

    Parameters
    ----------
    objective : {"amplitude", "power"}
        ``"amplitude"``: STA :math:`2.127\sqrt\Delta` and :math:`\mu^*` of eq. (26) (:math:`0.125\delta/\Delta`);
        ``"power"``: :math:`1.504\sqrt\Delta` and eq. (29) (:math:`0.1924\delta/\Delta`).
    """

    needs_conditions = True

    def __init__(self, name: str = "mu_star_rule", objective: str = "amplitude", env_kwargs: Mapping | None = None):
        super().__init__(name, "hybrid", env_kwargs)
        if objective not in ("amplitude", "power"):
            raise ValueError(f"objective must be 'amplitude' or 'power', got {objective!r}")
        self.objective = objective
        self.c1 = HB_AMPLITUDE_C1 if objective == "amplitude" else HB_POWER_C1
        self._env_kwargs = dict(env_kwargs or {})

    def mu_star(self, delta: float, Delta: float) -> float:
        """:math:`\\mu^*` of the rule's FOSMC and STA at bounds ``delta``, ``Delta`` (HB module)."""
        return critical_mu(M_FACTOR * delta, self.c1 * math.sqrt(Delta), K2_FACTOR * Delta, self.objective)

    def gains(self, mu, delta, Delta):
        if mu > self.mu_star(delta, Delta):
            return FirstOrderSMC(M_FACTOR * delta)
        return SuperTwisting(self.c1 * math.sqrt(Delta), K2_FACTOR * Delta)

    def for_condition(self, condition: Mapping, **evaluation: Any) -> ConstantActionPolicy:
        """The rule's choice at ``condition`` as a constant policy of the chosen family
        (``evaluation``: the evaluator's seed etc., not needed by a fixed rule)."""
        mu, delta, Delta = _condition_triple(condition)
        g = self.gains(mu, delta, Delta)
        family = "sta" if isinstance(g, SuperTwisting) else "fosmc"
        amap = action_map_for(family, self._env_kwargs)
        return ConstantActionPolicy(self.name, family, amap.gains_to_action(g, delta, Delta))


class ConstantActionPolicy:
    """The same action at every observation (a pinned condition's constant gains)."""

    def __init__(self, name: str, controller: str, action):
        self.name, self.controller = str(name), controller
        self.action = np.asarray(action, dtype=np.float32).ravel()
        if self.action.shape != (ActionMap(controller).dim,):
            raise ValueError(f"action must have {ActionMap(controller).dim} entries for controller "
                             f"{controller!r}, got {self.action.shape}")

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation)
        if obs.ndim == 1:
            return self.action.copy(), state
        return np.tile(self.action, (obs.shape[0], 1)), state

    def __repr__(self) -> str:
        return f"ConstantActionPolicy(name={self.name!r}, controller={self.controller!r}, action={self.action})"


def constant_baselines(env_kwargs: dict | None = None) -> dict[str, GainRulePolicy]:
    """The constant-coefficient rules of paper 000 (:data:`CONSTANT_BASELINES`; the same action at
    every condition), keyed by name. ``env_kwargs``: the env's arguments (``controller`` is ignored:
    each policy has its own family). The full registry is :func:`baselines.registry.make_baselines`."""
    kw = rule_env_kwargs(env_kwargs)
    return {
        "sta_classical": StaPolicy("sta_classical", LEVANT_C1, K2_FACTOR, kw),
        "sta_hb_amplitude": StaPolicy("sta_hb_amplitude", HB_AMPLITUDE_C1, K2_FACTOR, kw),
        "sta_hb_power": StaPolicy("sta_hb_power", HB_POWER_C1, K2_FACTOR, kw),
        "fosmc": FosmcPolicy("fosmc", M_FACTOR, kw),
        # the HB design for the env's own reward (baselines/hb_reward.py)
        "sta_hb_reward": StaPolicy("sta_hb_reward", sta_hb_reward_coefficient(kw), K2_FACTOR, kw),
    }


def rule_env_kwargs(env_kwargs: dict | None) -> dict:
    """The env arguments a rule keeps: all but ``controller`` (each rule acts in its own family)."""
    return {k: v for k, v in dict(env_kwargs or {}).items() if k != "controller"}
