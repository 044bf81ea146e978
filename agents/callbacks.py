"""Training callbacks and the pinned-condition evaluation env.

The tqdm bar here starts from the model's step count on resume (SB3's own ``progress_bar=True``
bar, which needs ``rich``, counts from 0). Checkpoints, evaluations and the best model are written
atomically (see :mod:`agents.rundir`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from chatter_gym.envs.registration import ENV_ID, EPISODE_STEPS
from chatter_gym.envs.sb3 import info_columns

from .rundir import atomic_save_model

__all__ = ["PinnedConditions", "TqdmCallback", "AtomicCheckpointCallback", "RunEvalCallback", "PhysicsLogger"]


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


def final_timesteps(start: int, total: int, rollout: int) -> int:
    """The step count at which an on-policy ``learn`` stops: it collects whole rollouts of
    ``rollout`` (``n_steps * n_envs``) steps from ``start`` until it reaches ``total``.

    >>> final_timesteps(0, 60_000, 64 * 16)  # the quick preset: 59 rollouts of 1024 steps
    60416
    >>> final_timesteps(0, 512, 32 * 4), final_timesteps(70_000, 60_000, 1024)
    (512, 70000)
    """
    if total <= start:
        return int(start)
    return int(start + -(-(total - start) // rollout) * rollout)


class TqdmCallback(BaseCallback):
    """A tqdm progress bar over environment steps (starts from the model's step count on resume).

    Its total is the step count at which training really stops (:func:`final_timesteps`: SB3's PPO
    rounds ``total_timesteps`` up to whole rollouts), so the bar ends full, not past its total."""

    def __init__(self, total_timesteps: int):
        super().__init__()
        self.total = int(total_timesteps)
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        start = self.model.num_timesteps
        total = int(self.locals.get("total_timesteps", self.total))  # learn()'s, counted from step 0 on resume
        n_steps = getattr(self.model, "n_steps", None)
        if n_steps:
            total = final_timesteps(start, total, n_steps * self.training_env.num_envs)
        self.total = total
        self.bar = tqdm(total=total, initial=start, unit="step", desc="train")

    def _on_step(self) -> bool:
        self.bar.update(self.model.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _align_to_global_steps(cb: BaseCallback) -> None:
    # SB3 counts calls from the start of each learn(): on resume, count from the model's step
    # instead, so checkpoints and evaluations fall on the same steps as in an uninterrupted run
    cb.n_calls = cb.model.num_timesteps // cb.training_env.num_envs


class AtomicCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback`` whose files are complete or absent (temporary name, then rename).

    Checkpoints fall on multiples of ``save_freq`` calls counted from step 0, across resumes.
    """

    def _on_training_start(self) -> None:
        _align_to_global_steps(self)

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            atomic_save_model(self.model, self._checkpoint_path(extension="zip"))
        return True


class RunEvalCallback(EvalCallback):
    """SB3's ``EvalCallback`` with atomic writes and a history carried over from a resumed run.

    ``history`` (from :func:`agents.rundir.eval_history`) is prepended, so ``evaluations.npz`` of a
    resumed run holds the evaluations before the interruption as well as after it.
    """

    def __init__(self, eval_env, *, run_eval_dir: str | Path, history: Mapping | None = None, **kwargs):
        super().__init__(eval_env, log_path=None, best_model_save_path=None, **kwargs)
        self.run_eval_dir = Path(run_eval_dir)
        self.final_path = self.run_eval_dir / "evaluations.npz"
        # np.savez keeps a name that already ends in .npz: the write goes to a temporary file
        self.log_path = str(self.run_eval_dir / f".evaluations.{os.getpid()}.tmp.npz")
        h = history or {}
        self.evaluations_timesteps = list(h.get("timesteps", []))
        self.evaluations_results = list(h.get("results", []))
        self.evaluations_length = list(h.get("ep_lengths", []))

    def _init_callback(self) -> None:
        super()._init_callback()
        self.run_eval_dir.mkdir(parents=True, exist_ok=True)

    def _on_training_start(self) -> None:
        super()._on_training_start()
        _align_to_global_steps(self)

    def _on_step(self) -> bool:
        best = self.best_mean_reward
        go_on = super()._on_step()
        tmp = Path(self.log_path)
        if tmp.exists():
            os.replace(tmp, self.final_path)
        if self.best_mean_reward > best:
            atomic_save_model(self.model, self.run_eval_dir / "best_model.zip")
        return go_on


class PhysicsLogger(BaseCallback):
    """Per rollout, the physics behind the reward and the gains applied, beside SB3's scalars.

    Means over every env step of the rollout. ``physics/``: ``amplitude_ratio`` (A/A_ref) and
    ``power_ratio`` (P/P_ref) over the steps that did not diverge, ``sta_fraction`` (share of steps
    that used the STA), ``reward_amplitude`` and ``reward_power`` (the two reward terms) and
    ``divergence_rate``. ``gains/``: the gains applied (``info["k1"]``, ``["k2"]``, ``["M"]``), each
    over the steps of the family it belongs to (``k1``, ``k2`` over the STA's steps, ``M`` over the
    FOSMC's: the env reports 0 for the other family's gains), and the same gains scaled as the
    action space scales them, ``c1 = k1 / sqrt(Delta)``, ``c2 = k2 / Delta``, ``m = M / delta``
    (comparable across conditions, whose raw gains span decades). A tag with no step in a rollout
    (``M`` when only the STA ran) is not written for it.
    """

    _READ = ("diverged", "sta", "reward_amplitude", "reward_power", "amplitude", "A_ref", "power", "P_ref",
             "k1", "k2", "Delta", "M", "delta")  # the info keys it reads

    def __init__(self):
        super().__init__()
        self._rows: list = []  # every step's infos of the rollout, read at its end

    def _on_step(self) -> bool:
        self._rows.extend(self.locals.get("infos", ()))
        return True

    def _on_rollout_end(self) -> None:
        c = info_columns(self._rows, self._READ)  # the SB3 adapter's rows: a gather a key for the rollout
        self._rows = []
        physics = ~np.isnan(c["A_ref"])  # an env without the physics in its info: nothing logged
        c = {k: v[physics] for k, v in c.items()}
        if not len(c["A_ref"]):
            return
        diverged, sta = c["diverged"] == 1.0, c["sta"] == 1.0  # (NaN: absent, False)
        means = {"physics/divergence_rate": diverged.astype(float), "physics/sta_fraction": sta.astype(float),
                 "physics/reward_amplitude": c["reward_amplitude"], "physics/reward_power": c["reward_power"]}
        ok = ~diverged
        means["physics/amplitude_ratio"] = c["amplitude"][ok] / c["A_ref"][ok]
        means["physics/power_ratio"] = c["power"][ok] / c["P_ref"][ok]
        gains = ~np.isnan(c["k1"])  # an env without the gains in its info: physics only
        s, f = sta & gains, ~sta & gains  # the gains were applied, diverged or not
        means.update({"gains/k1": c["k1"][s], "gains/k2": c["k2"][s], "gains/c1": c["k1"][s] / np.sqrt(c["Delta"][s]),
                      "gains/c2": c["k2"][s] / c["Delta"][s], "gains/M": c["M"][f], "gains/m": c["M"][f] / c["delta"][f]})
        for tag, values in means.items():
            if len(values):
                self.logger.record(tag, float(np.mean(values)))
