"""Episodes of ``Chattering-v0`` on one pinned condition: the one simulation path shared by the
evaluation and the oracle search (so the oracle's search value *is* its evaluated reward)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from chatter_gym.envs import EPISODE_STEPS, ChatteringVectorEnv
from chatter_gym.envs.conditions import RESET_OPTIONS
from chatter_gym.validation import check_int

__all__ = ["run_episodes", "episode_rewards", "STEP_KEYS", "PROTOCOLS", "protocol_env"]

#: How a policy of family "sta" or "fosmc" is scored. ``"family"``: in its family's env,
#: so a FOSMC design starts after a FOSMC warm-up. ``"hybrid"``: in the hybrid env, its
#: actions lifted exactly into the hybrid map ([1, a_c1, a_c2, 0], [-1, 0, 0, a_m]), so every
#: policy, learned or not, starts from the same state after the same (STA) warm-up.
PROTOCOLS = ("family", "hybrid")

DEFAULT_MAX_EPISODE_STEPS = EPISODE_STEPS  # as registered
#: Per-step quantities collected from the env's info.
STEP_KEYS = ("amplitude", "frequency", "power", "k1", "k2", "M", "sta", "diverged", "delta", "Delta")


def split_env_kwargs(env_kwargs: Mapping | None) -> tuple[dict, int]:
    """``(EnvConfig arguments, max_episode_steps)`` from env arguments that may hold the latter."""
    kw = dict(env_kwargs or {})
    steps = kw.pop("max_episode_steps", DEFAULT_MAX_EPISODE_STEPS)
    steps = check_int("max_episode_steps", steps, 1)
    kw.pop("render_mode", None)
    return kw, int(steps)


def check_protocol(protocol: str) -> str:
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    return protocol


def protocol_env(family: str, act: Callable[[np.ndarray], np.ndarray], protocol: str):
    """``(controller, act)`` that score a policy of ``family`` under ``protocol`` (:data:`PROTOCOLS`)."""
    if check_protocol(protocol) == "family" or family not in ("sta", "fosmc"):
        return family, act

    def lifted(obs):
        a = np.asarray(act(obs), dtype=np.float32)
        a = a.reshape(-1, 2 if family == "sta" else 1)
        z = np.zeros((len(a), 1), np.float32)
        if family == "sta":
            return np.hstack([np.ones_like(z), a, z])
        return np.hstack([-np.ones_like(z), z, z, a])

    return "hybrid", lifted


def run_episodes(act: Callable[[np.ndarray], np.ndarray], condition: Mapping, *, controller: str,
                 env_kwargs: Mapping | None, seeds: list[int]) -> dict[str, np.ndarray]:
    """Run one episode per seed in a :class:`ChatteringVectorEnv` pinned at ``condition``.

    Sub-env ``i`` is seeded with ``seeds[i]`` (equal seeds give equal initial states and phases
    whatever the policy or family: the sampler draws every random number regardless of options).

    Returns ``reward`` and :data:`STEP_KEYS` arrays of shape ``(steps, n)`` and the bool mask
    ``valid`` of the steps inside each episode (a diverged episode ends early)."""
    kw, steps = split_env_kwargs(env_kwargs)
    # the policy's action space replaces the env's: "residual" is the hybrid family with residual actions
    residual = controller == "residual"
    kw.update(controller="hybrid" if residual else controller, actions="residual" if residual else "absolute")
    options = {k: float(v) for k, v in condition.items() if k in RESET_OPTIONS}
    if "mu" not in options or "Omega" not in options:
        raise ValueError(f"condition must pin mu and Omega, got {dict(condition)!r}")
    n = len(seeds)
    env = ChatteringVectorEnv(n, max_episode_steps=steps, **kw)
    try:
        obs, _ = env.reset(seed=[int(s) for s in seeds], options=options)
        out = {k: np.zeros((steps, n)) for k in ("reward",) + STEP_KEYS}
        valid = np.zeros((steps, n), bool)
        alive = np.ones(n, bool)
        for t in range(steps):
            a = np.asarray(act(obs), dtype=np.float32).reshape(n, -1)
            obs, r, term, trunc, info = env.step(a)
            valid[t] = alive
            out["reward"][t] = r
            for k in STEP_KEYS:
                out[k][t] = info[k]
            alive &= ~(term | trunc)
            if not alive.any():
                break
    finally:
        env.close()
    out["valid"] = valid
    return out


def episode_rewards(steps: dict[str, np.ndarray]) -> np.ndarray:
    """Mean reward per decision step of each episode (the quantity the oracle maximises)."""
    v = steps["valid"]
    return np.where(v, steps["reward"], 0.0).sum(axis=0) / np.maximum(v.sum(axis=0), 1)
