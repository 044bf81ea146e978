"""stable-baselines3 ``VecEnv`` over the native Gymnasium vector env (SB3 is imported here only).

SB3 expects same-step autoreset: the step that ends an episode returns the next episode's first
observation and puts the last one in ``infos[i]["terminal_observation"]``, with
``infos[i]["TimeLimit.truncated"]`` telling a time limit from a termination (for bootstrapping).

:func:`make_sb3_vec_env` wraps the adapter in SB3's ``VecMonitor``, so every finished episode puts
Monitor's ``info["episode"] = {"r", "l", "t"}`` in its step info: PPO logs ``rollout/ep_rew_mean``
and ``ep_len_mean``, and ``evaluate_policy`` counts whole episodes (no Monitor warning).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .registration import ENV_ID, EPISODE_STEPS, env_kwargs_of
from .vector import ChatteringVectorEnv

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """Wrap a :class:`ChatteringVectorEnv` in ``"same_step"`` autoreset mode as an SB3 ``VecEnv``."""

    def __init__(self, venv: ChatteringVectorEnv):
        if venv.autoreset_mode.name != "SAME_STEP":
            raise ValueError("venv must use autoreset_mode='same_step' (SB3's convention)")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed_value: int | None = None

    def reset(self) -> np.ndarray:
        obs, info = self.venv.reset(seed=self._seed_value)
        self._seed_value = None  # SB3 seeds once; later resets continue the streams
        self.reset_infos = _split(info, self.num_envs)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        done = terminated | truncated
        final_obs = info.get("final_obs")
        infos = _split(info.get("final_info", info) if done.any() else info, self.num_envs)
        live = _split(info, self.num_envs) if done.any() else infos
        for i in range(self.num_envs):
            if done[i]:
                infos[i]["terminal_observation"] = final_obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                self.reset_infos[i] = live[i]
            else:
                infos[i] = live[i]
        return obs, reward.astype(np.float32), done, infos

    def seed(self, seed: int | None = None):
        self._seed_value = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None] * self.num_envs


def _split(info: dict, n: int) -> list[dict]:
    """Gymnasium's dict of arrays (with ``_key`` masks) into SB3's list of per-env dicts.

    One ``tolist()`` per key (Python scalars, as ``.item()`` gives) and one ``dict(zip(...))`` per
    sub-env over the keys every sub-env has (this runs every step for every sub-env;
    ``benchmarks/bench_env.py --python-layer`` times it beside a copy of the same data). A key that only
    some sub-envs have (a partial ``_key`` mask) is added to theirs afterwards."""
    keys: list[str] = []
    columns: list[list] = []
    partial: list[tuple[str, list, np.ndarray]] = []
    for k, v in info.items():
        if k.startswith("_") or k in ("final_obs", "final_info"):
            continue
        values = v.tolist() if isinstance(v, np.ndarray) and v.ndim == 1 else [
            x.item() if hasattr(x, "item") else x for x in v]
        mask = info.get("_" + k)
        if mask is None or np.count_nonzero(mask) == len(mask):  # (a third of mask.all()'s cost)
            keys.append(k)
            columns.append(values)
        else:
            partial.append((k, values, mask))
    out = [dict(zip(keys, row)) for row in zip(*columns)] if columns else [{} for _ in range(n)]
    for k, values, mask in partial:
        for i in np.flatnonzero(mask).tolist():
            out[i][k] = values[i]
    return out


def make_sb3_vec_env(num_envs: int = 8, seed: int | None = None, max_episode_steps: int = EPISODE_STEPS,
                     env_id: str = ENV_ID, **kwargs: Any) -> VecMonitor:
    """An SB3 ``VecEnv`` of ``num_envs`` sub-envs of ``env_id`` with episode statistics.

    ``kwargs`` are env arguments on top of the id's built-in ones (e.g. ``env_id=
    "ChatteringHybrid-v0"`` is the hybrid family in the robust box). The result is
    ``VecMonitor(SB3VecEnv(...))``: Monitor semantics, ``info["episode"]`` at each episode end.
    """
    venv = ChatteringVectorEnv(num_envs, max_episode_steps=max_episode_steps, autoreset_mode="same_step",
                               **env_kwargs_of(env_id, kwargs))
    env = SB3VecEnv(venv)
    if seed is not None:
        env.seed(seed)
    return VecMonitor(env)
