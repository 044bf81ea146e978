"""The env's id and episode length, one copy for the project, and its Gymnasium registration."""

import gymnasium as gym

__all__ = ["ENV_ID", "EPISODE_STEPS", "register"]

#: The Gymnasium id of the gain-scheduling task.
ENV_ID = "Chattering-v0"
#: Decisions per episode (TimeLimit of ``gymnasium.make``, default of the vector env and the tools).
EPISODE_STEPS = 20


def register() -> None:
    """Register :data:`ENV_ID` (single and vector entry points) once; the entry points are strings,
    so registering imports neither the env nor SB3."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="chatter_gym.envs.chattering:ChatteringEnv",
                     vector_entry_point="chatter_gym.envs.vector:ChatteringVectorEnv",
                     max_episode_steps=EPISODE_STEPS)
