"""The ``Chattering-v0`` environment: single env, native vector env, spaces and SB3 adapter.

``controller`` picks the physics family ("sta", "fosmc", "hybrid") and ``actions`` how an action
sets its gains ("absolute", or "residual": corrections of a model-based design, hybrid only).

Importing this package imports only :mod:`.registration` (gymnasium); the other names load their
module on first use, so ``import chatter_gym`` registers the ids without importing the simulator.
``chatter_gym.envs.sb3`` (the stable-baselines3 bridge) is imported on demand only.
"""

from importlib import import_module

from .registration import ENV_ID, EPISODE_STEPS, VARIANTS

__all__ = ["ChatteringEnv", "ChatteringVectorEnv", "EnvConfig", "ActionMap", "ConditionSampler",
           "action_to_gains", "gains_to_action", "squash_log", "unsquash_log", "CONTROLLERS", "OBS_SCALES",
           "DEFAULT_RANGES", "ENV_ID", "EPISODE_STEPS", "VARIANTS"]

#: Name -> the submodule that defines it (loaded on first access).
_LAZY = {"ChatteringEnv": "chattering", "ChatteringVectorEnv": "vector", "EnvConfig": "config",
         "ConditionSampler": "conditions", "DEFAULT_RANGES": "conditions",
         **{n: "spaces" for n in ("ActionMap", "action_to_gains", "gains_to_action", "squash_log", "unsquash_log",
                                  "CONTROLLERS", "OBS_SCALES")}}


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
