"""Training callbacks and the pinned-condition evaluation env.

SB3's own ``progress_bar=True`` needs ``rich``, which the ``rl`` extra does not install; the tqdm
bar here needs only ``tqdm``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from chatter_gym.envs.registration import ENV_ID, EPISODE_STEPS

__all__ = ["PinnedConditions", "make_pinned_vec_env", "TqdmCallback"]


class PinnedConditions(gym.Wrapper):
    """Every reset uses the same seed and the same pinned condition (``mu``, ``alpha``, ``Omega``).

    So an evaluation episode is the same experiment each time it is run: differences between
    evaluations come from the policy only.
    """

    def __init__(self, env: gym.Env, condition: Mapping[str, float], seed: int = 0):
        super().__init__(env)
        self.condition = {k: float(v) for k, v in condition.items()}
        self.pinned_seed = int(seed)

    def reset(self, *, seed=None, options=None):
        return self.env.reset(seed=self.pinned_seed, options={**self.condition, **(options or {})})


def make_pinned_vec_env(conditions: Sequence[Mapping[str, float]], env_id: str = ENV_ID,
                        seed: int = 0, max_episode_steps: int = EPISODE_STEPS, **env_kwargs: Any) -> DummyVecEnv:
    """A ``DummyVecEnv`` with one sub-env per condition.

    With ``n_eval_episodes = len(conditions)``, SB3's ``evaluate_policy`` runs exactly one episode
    per sub-env (it assigns ``(n + i) // n_envs`` episodes to sub-env ``i``), i.e. one per condition.
    """
    import chatter_gym  # noqa: F401 - registers the env id

    def factory(cond):
        # Monitor: SB3's evaluate_policy reads episode returns from it (no wrapper warning)
        return lambda: Monitor(PinnedConditions(gym.make(env_id, max_episode_steps=max_episode_steps,
                                                         **env_kwargs), cond, seed))

    return DummyVecEnv([factory(c) for c in conditions])


class TqdmCallback(BaseCallback):
    """A tqdm progress bar over environment steps (starts from the model's step count on resume)."""

    def __init__(self, total_timesteps: int):
        super().__init__()
        self.total = int(total_timesteps)
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, unit="step", desc="train")

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
