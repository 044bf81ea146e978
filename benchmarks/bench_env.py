"""Env throughput (not a test): random-action env-steps/s for the single env and the native vector
env at 1, 16, 64 sub-envs, and SB3 PPO training throughput on Chattering-v0 beside the same PPO
on a trivial constant-cost env. ``--accuracy`` also reports the reward change of the default
resolution against a fine one.

    python benchmarks/bench_env.py [--steps 2000] [--ppo-steps 4096] [--accuracy]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import chatter_gym  # noqa: F401
from chatter_gym.envs import ENV_ID, ChatteringEnv, ChatteringVectorEnv


class ConstantCostVecEnv(ChatteringVectorEnv):
    """Same spaces, episode length and SAME_STEP bookkeeping as Chattering-v0, no simulation."""

    def reset(self, *, seed=None, options=None):
        self._t = np.zeros(self.num_envs, np.int64)
        return np.zeros((self.num_envs, *self.single_observation_space.shape), np.float32), {}

    def step(self, actions):
        self._t += 1
        trunc = self._t >= self.max_episode_steps
        self._t[trunc] = 0
        obs = np.zeros((self.num_envs, *self.single_observation_space.shape), np.float32)
        info = {"final_obs": obs.copy(), "final_info": {}, "_final_obs": trunc} if trunc.any() else {}
        return obs, -np.ones(self.num_envs), np.zeros(self.num_envs, bool), trunc, info


def bench_single(steps: int) -> float:
    env = gym.make(ENV_ID)
    env.action_space.seed(0)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_vector(n: int, steps: int) -> float:
    venv = gym.make_vec(ENV_ID, num_envs=n)
    venv.action_space.seed(0)
    venv.reset(seed=0)
    calls = max(1, steps // n)
    t0 = time.perf_counter()
    for _ in range(calls):
        venv.step(venv.action_space.sample())
    return calls * n / (time.perf_counter() - t0)


def bench_ppo(venv, timesteps: int, n_envs: int) -> float:
    from stable_baselines3 import PPO

    from chatter_gym.envs.sb3 import SB3VecEnv

    env = SB3VecEnv(venv)
    model = PPO("MlpPolicy", env, n_steps=256 // n_envs * 4, batch_size=64, n_epochs=4, seed=0, verbose=0,
                device="cpu")
    model.learn(256)  # warm up torch and the kernel
    t0 = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    return timesteps / (time.perf_counter() - t0)


def accuracy(n_conditions: int = 12) -> tuple[float, float]:
    """Median and largest reward change, coarse default resolution vs 400 steps per period (random actions)."""
    diffs = []
    rng = np.random.default_rng(0)
    for k in range(n_conditions):
        acts = rng.uniform(-1, 1, (4, 2))
        rs = []
        for spp, sppd in ((32, 16), (400, 400)):
            env = ChatteringEnv(steps_per_period=spp, steps_per_disturbance_period=sppd)
            env.reset(seed=k)
            rs.append([env.step(a)[1] for a in acts])
        diffs.extend(np.abs(np.subtract(*rs)))
    return float(np.median(diffs)), float(np.max(diffs))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--ppo-steps", type=int, default=4096)
    p.add_argument("--ppo-envs", type=int, default=16)
    p.add_argument("--accuracy", action="store_true")
    a = p.parse_args()
    bench_vector(4, 8)  # compile / load the kernel before timing
    rows = [("single env", 1, bench_single(a.steps))]
    for n in (1, 16, 64):
        rows.append(("vector env", n, bench_vector(n, max(a.steps, 4 * n))))
    print(f"{'env':<28}{'num_envs':>9}{'env-steps/s':>14}{'ms/env-step':>13}")
    for name, n, sps in rows:
        print(f"{name:<28}{n:>9}{sps:>14.0f}{1e3 / sps:>13.3f}")
    n = a.ppo_envs
    chat = bench_ppo(ChatteringVectorEnv(n, autoreset_mode="same_step"), a.ppo_steps, n)
    triv = bench_ppo(ConstantCostVecEnv(n, autoreset_mode="same_step"), a.ppo_steps, n)
    print(f"\nPPO (MlpPolicy 64x64, {n} envs, n_steps={256 // n * 4}, 4 epochs), timesteps/s:")
    print(f"  Chattering-v0        {chat:10.0f}")
    print(f"  constant-cost env    {triv:10.0f}")
    print(f"  ratio                {chat / triv:10.2f}   (target >= 0.5)")
    if a.accuracy:
        med, worst = accuracy()
        print(f"\n|reward(32/16 steps per period) - reward(400/400)|: median {med:.1e}, max {worst:.1e}")


if __name__ == "__main__":
    main()
