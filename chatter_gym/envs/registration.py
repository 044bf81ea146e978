"""The env's ids and episode length, one copy for the project, and their Gymnasium registration.

Each registered id carries its arguments (:data:`VARIANTS`), so that any client works from the id
alone: clients that build envs from an id only (the RL Zoo's evaluation env, ``record_video``, the
workers of SB3's ``SubprocVecEnv`` under spawn/forkserver) cannot be handed ``env_kwargs`` reliably.

The ``"chatter_gym:<id>"`` form (e.g. ``gym.make("chatter_gym:Chattering-v0")``) imports the
package first, so it also works in a fresh worker process that never imported ``chatter_gym``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import gymnasium as gym

__all__ = ["ENV_ID", "EPISODE_STEPS", "VARIANTS", "MEASURED_ENV_ID", "MEASURED_ENV_KWARGS", "MEASURED_EPISODE_STEPS",
           "RESIDUAL_ENV_ID", "MEASURED_RESIDUAL_ENV_ID", "register", "env_kwargs_of", "is_chattering_id"]

#: The Gymnasium id of the gain-scheduling task.
ENV_ID = "Chattering-v0"
#: Decisions per episode (TimeLimit of ``gymnasium.make``, default of the vector env and the tools).
EPISODE_STEPS = 20

#: Setting B: the actuator is unknown. The agent sees only the last interval's measured A, omega, P,
#: its previous action and the bounds delta, Delta; mu (and alpha, Omega) random-walk within an
#: episode (drift), episodes are long enough to adapt, the ranges cover the held-out grid of
#: agents.compare, and the action box keeps k2 >= 1.1 Delta, M >= 1.1 delta (the robustness margin
#: of every baseline; docs/agents.md).
MEASURED_ENV_ID = "ChatteringMeasured-v0"
MEASURED_EPISODE_STEPS = 40
MEASURED_ENV_KWARGS = {"controller": "hybrid", "observation": "measured", "drift": 0.05,
                       "mu_range": (4e-4, 0.25), "Omega_range": (0.4, 400.0),
                       "c2_range": (1.1, 8.0), "m_range": (1.1, 8.0)}
#: Setting A with residual actions: the hybrid family, each action a correction of hb_reward_rule.
RESIDUAL_ENV_ID = "ChatteringResidual-v0"
#: Setting B with residual actions around hb_identify (the HB design at the mu identified from the
#: last measurement; chatter_gym.envs.residual): zero = hb_identify.
MEASURED_RESIDUAL_ENV_ID = "ChatteringMeasuredResidual-v0"
#: Episode length of the ids whose episodes are not :data:`EPISODE_STEPS` long.
_EPISODE_STEPS_OF = {MEASURED_ENV_ID: MEASURED_EPISODE_STEPS, MEASURED_RESIDUAL_ENV_ID: MEASURED_EPISODE_STEPS}
#: The robust action box k2 >= 1.1 Delta, M >= 1.1 delta that every baseline uses.
_ROBUST_BOX = {"c2_range": (1.1, 8.0), "m_range": (1.1, 8.0)}

#: Registered id -> the env arguments built into it (on top of ChatteringEnv's defaults).
VARIANTS: Mapping[str, Mapping] = MappingProxyType({
    ENV_ID: MappingProxyType({}),
    # The PPO setting of agents/hyperparams/ppo.yml: the agent picks STA or FOSMC each step, in the robust box
    "ChatteringHybrid-v0": MappingProxyType({"controller": "hybrid", **_ROBUST_BOX}),
    MEASURED_ENV_ID: MappingProxyType(MEASURED_ENV_KWARGS),
    # Setting A with residual actions: the hybrid family in the robust box, each action a bounded
    # correction of hb_reward_rule's design (chatter_gym.envs.residual; zero = the rule)
    RESIDUAL_ENV_ID: MappingProxyType({"controller": "hybrid", "actions": "residual", **_ROBUST_BOX}),
    # Setting B with residual actions: the measured observation and drift of ChatteringMeasured-v0,
    # each action a bounded correction of hb_identify's design (the base's mu_hat is observed)
    MEASURED_RESIDUAL_ENV_ID: MappingProxyType({**MEASURED_ENV_KWARGS, "actions": "residual"}),
})


def register() -> None:
    """Register every id of :data:`VARIANTS` (single and vector entry points) once; the entry
    points are strings, so registering imports neither the env nor SB3."""
    for env_id, kwargs in VARIANTS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="chatter_gym.envs.chattering:ChatteringEnv",
                         vector_entry_point="chatter_gym.envs.vector:ChatteringVectorEnv",
                         max_episode_steps=_EPISODE_STEPS_OF.get(env_id, EPISODE_STEPS), kwargs=dict(kwargs))


def env_kwargs_of(env_id: str, env_kwargs: Mapping | None = None) -> dict:
    """The full env arguments of ``env_id`` with ``env_kwargs`` on top (the id's built-in ones first).

    Raises
    ------
    ValueError
        If ``env_id`` is not registered.
    """
    register()
    try:
        spec = gym.spec(env_id)
    except gym.error.Error as e:
        raise ValueError(f"env id {env_id!r} is not registered ({e}); registered chatter_gym ids: "
                         f"{list(VARIANTS)}") from None
    return {**dict(spec.kwargs or {}), **dict(env_kwargs or {})}


def is_chattering_id(env_id: str) -> bool:
    """Whether ``env_id`` is a :class:`~chatter_gym.envs.ChatteringEnv` (any variant, any prefix)."""
    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        return False
    return spec.entry_point == "chatter_gym.envs.chattering:ChatteringEnv"
