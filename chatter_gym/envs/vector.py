"""Native vector env of ``Chattering-v0``: all sub-envs advance in one batched kernel call."""

from __future__ import annotations

from typing import Any

import inspect

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .config import env_signature, make_config
from .core import ChatteringCore
from ..validation import check_int
from .registration import EPISODE_STEPS

__all__ = ["ChatteringVectorEnv"]

_MODES = {AutoresetMode.NEXT_STEP: AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP: AutoresetMode.SAME_STEP,
          "nextstep": AutoresetMode.NEXT_STEP, "samestep": AutoresetMode.SAME_STEP}


def _with_masks(info: dict) -> dict:
    """Gymnasium's vector info convention: every key ``k`` has a boolean mask ``_k`` (all True
    where none is given; the masks of equal length are rows of one array, each its own memory)."""
    missing = [k for k in info if not k.startswith("_") and "_" + k not in info]
    lengths = [0 if isinstance(info[k], dict) else len(info[k]) for k in missing]
    for n in set(lengths):
        group = [k for k, m in zip(missing, lengths) if m == n]
        for k, mask in zip(group, np.ones((len(group), n), bool)):
            info["_" + k] = mask
    return info


class ChatteringVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~chatter_gym.envs.ChatteringEnv` (same arguments, same spec).

    Each step is one :meth:`LoopBatch.advance <chatter_gym.sim.LoopBatch.advance>` for all
    sub-envs (no Python loop over sub-envs except at resets and with drift). Sub-env ``i`` seeded
    with ``seed + i`` is step-for-step identical to a single env seeded with ``seed + i``.

    Parameters
    ----------
    num_envs : int >= 1
    max_episode_steps : int >= 1, default 20
        Truncation (never termination) after this many decisions.
    autoreset_mode : "next_step" (default) or "same_step"
        ``NEXT_STEP``: the step after an episode end resets that sub-env (reward 0, obs of the new
        episode); one kernel call per step. ``SAME_STEP``: the ending step returns the new
        episode's first observation, the final one in ``info["final_obs"]`` (SB3's convention;
        the reset warm-up then costs a second kernel call in that step).
    render_mode : None
        Render a single env instead.
    controller, actions, observation, ... : keyword-only
        The arguments of :class:`~chatter_gym.envs.ChatteringEnv` (:class:`~chatter_gym.envs.EnvConfig`'s
        fields; the signature lists them with their defaults).
    """

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = EPISODE_STEPS,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, render_mode=None, **kwargs: Any):
        check_int("num_envs", num_envs, 1)
        check_int("max_episode_steps", max_episode_steps, 1, allow_none=True)
        mode = _MODES.get(autoreset_mode if isinstance(autoreset_mode, AutoresetMode)
                          else str(autoreset_mode).lower().replace("_", ""))
        if mode is None:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {autoreset_mode!r}")
        if render_mode is not None:
            raise ValueError("render_mode must be None for the vector env (render a single env)")
        self.config = make_config(**kwargs)
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.single_action_space = self.config.action_space
        self.single_observation_space = self.config.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_map = self.config.action_map
        self._core = ChatteringCore(self.config, self.num_envs)
        self._elapsed = np.zeros(self.num_envs, np.int64)
        self._needs_reset = np.zeros(self.num_envs, bool)
        self._all = np.arange(self.num_envs)

    __init__.__signature__ = env_signature(
        *(inspect.Parameter(n, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=d) for n, d in (
            ("num_envs", 1), ("max_episode_steps", EPISODE_STEPS), ("autoreset_mode", AutoresetMode.NEXT_STEP),
            ("render_mode", None))))

    def _seed(self, seed) -> None:
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or a list of {self.num_envs} seeds, got {seed!r}")
        for i, s in enumerate(seeds):
            if s is not None or self._core.rngs[i] is None:
                self._core.rngs[i] = seeding.np_random(s)[0]

    def reset(self, *, seed=None, options: dict | None = None):
        self._seed(seed)
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seed if isinstance(seed, int) else None)
        self._core.begin_reset(self._all, options)
        self._core.advance(np.ones(self.num_envs, bool))
        self._elapsed[:] = 0
        self._needs_reset[:] = False
        _, _, info = self._core.outcome(self._all)
        return self._core.observe(self._all), _with_masks(info)

    def step(self, actions):
        if self._core.batch is None:
            raise RuntimeError("call reset() before step()")
        core, N = self._core, self.num_envs
        actions = np.asarray(actions, dtype=float).reshape(N, -1)
        resetting = self._needs_reset.copy()
        stepping = ~resetting
        if resetting.any():
            core.begin_reset(np.flatnonzero(resetting))
            self._elapsed[resetting] = 0
        if stepping.any():
            core.apply_actions(np.flatnonzero(stepping), actions[stepping])
        core.advance(np.ones(N, bool))
        reward, terminated, info = core.outcome(self._all)
        reward = np.where(resetting, 0.0, reward)
        terminated = terminated & stepping
        self._elapsed[stepping] += 1
        truncated = stepping & ~terminated
        if self.max_episode_steps is not None:
            truncated &= self._elapsed >= self.max_episode_steps
        else:
            truncated &= False
        done = terminated | truncated
        obs = core.observe(self._all)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            idx = np.flatnonzero(done)
            info["final_obs"] = np.where(done[:, None], obs, 0.0).astype(np.float32)
            info["final_info"] = _with_masks({k: v.copy() for k, v in info.items() if k != "final_obs"})
            info["_final_obs"] = done.copy()
            info["_final_info"] = done.copy()
            core.begin_reset(idx)
            core.advance(done)  # the others stand still for 0 steps
            self._elapsed[idx] = 0
            obs[idx] = core.observe(idx)
            _, _, info_new = core.outcome(idx)
            for k, v in info_new.items():
                info[k][idx] = v
            self._needs_reset[:] = False
        else:
            self._needs_reset = done
        return obs, reward, terminated, truncated, _with_masks(info)

    def gains_to_action(self, controllers) -> np.ndarray:
        """Batched actions applying ``controllers[i]`` at sub-env i's current condition."""
        c = self._core
        return np.stack([self.action_map.gains_to_action(ctrl, c.alpha[i], c.alpha[i] * c.Omega[i], **c.rule_of(i))
                         for i, ctrl in enumerate(controllers)])

