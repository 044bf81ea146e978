"""The ``Chattering-v0`` environment: single env, native vector env, spaces and SB3 adapter.

``chatter_gym.envs.sb3`` (the stable-baselines3 bridge) is imported on demand only.
"""

from .chattering import ChatteringEnv
from .conditions import DEFAULT_RANGES, ConditionSampler
from .config import EnvConfig
from .spaces import CONTROLLERS, OBS_SCALES, ActionMap, action_to_gains, gains_to_action, squash_log, unsquash_log
from .registration import ENV_ID, EPISODE_STEPS, VARIANTS
from .vector import ChatteringVectorEnv

__all__ = ["ChatteringEnv", "ChatteringVectorEnv", "EnvConfig", "ActionMap", "ConditionSampler",
           "action_to_gains", "gains_to_action", "squash_log", "unsquash_log", "CONTROLLERS", "OBS_SCALES",
           "DEFAULT_RANGES", "ENV_ID", "EPISODE_STEPS", "VARIANTS"]
