"""Env throughput (not a test): random-action env-steps/s for the single env and the native vector
env at 1, 16, 64 sub-envs, and SB3 PPO training throughput with the training recipe of an env id
(``agents/hyperparams/ppo.yml``: its env arguments, n_envs, PPO hyperparameters, policy, torch
threads; default Chattering-v0, the PPO setting) beside the same PPO on a trivial constant-cost env
of the same spaces, interleaved in one run. ``--accuracy`` also reports the reward change of the
default resolution against a fine one.

    python benchmarks/bench_env.py [--steps 2000] [--ppo-steps 4096] [--ppo-repeats 2] [--env-id ID] [--preset P] [--accuracy]
    python benchmarks/bench_env.py --python-layer   # only the Python layer: resets and SB3 infos, CPU us
    python benchmarks/bench_env.py --breakdown      # where one env step of the PPO recipe goes, us

``--python-layer`` times the env's Python around the kernel: a reset of k of 16 sub-envs
(:meth:`ChatteringCore.begin_reset`, no kernel call) and the SB3 adapter's infos of one step
(``_split``) beside a copy of the same arrays, beside what PPO reads of them, and beside the same
dicts built from Python rows (the floor of an ``_split`` that made a dict per sub-env each step);
and ``PhysicsLogger`` over a rollout of 64 steps of the SB3 adapter, per timestep.

``--breakdown`` runs the recipe's training env (SB3 adapter and ``VecMonitor`` included) under
random actions with a timer around each part (the kernel call, the metrics' post-processing, the
resets, the actions, ``observe``, ``outcome``, the vector env's and the adapters' own code, the
``PhysicsLogger`` callback on the step's infos), and prints each part's exclusive wall time per
timestep (one sub-env step) beside PPO's own time per timestep on the constant-cost env: the
arithmetic of the PPO ratio, part by part.

``--preset`` takes a preset's environment arguments and policy too (setting A's recipe of record:
``--env-id ChatteringResidual-v0 --preset study_asymmetric``, the critic's phase entries and the
asymmetric policy on both envs).
"""

from __future__ import annotations

import argparse
import functools
import math
import time
from types import SimpleNamespace

import gymnasium as gym
import numpy as np

import chatter_gym  # noqa: F401
from chatter_gym.envs import ENV_ID, ChatteringEnv, ChatteringVectorEnv
from chatter_gym.sim.threads import use_threads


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


def ppo_config(env_id: str, n_envs: int | None, preset: str | None = None) -> dict:
    """The training recipe of ``env_id`` (``agents/hyperparams/ppo.yml``, as ``chatter-gym train`` resolves it)."""
    from agents.training import resolve_config

    return resolve_config(env_id, preset=preset, n_envs=n_envs)


def bench_ppo(cfg: dict, timesteps: int, trivial: bool, repeats: int = 1) -> float:
    """PPO timesteps per second of wall time and of this process's CPU time (threads summed; the
    steadier measure on a shared machine) with the recipe's hyperparameters, policy, torch threads
    and per-step callback (PhysicsLogger; the periodic evaluation and checkpoints are left out), on
    the recipe's env or on :class:`ConstantCostVecEnv` (same spaces, same episode length). Best of
    ``repeats``."""
    import torch
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.callbacks import PhysicsLogger
    from agents.training import _build_model, env_kwargs_of, make_training_env
    from chatter_gym.envs.sb3 import SB3VecEnv

    torch.set_num_threads(int(cfg.get("torch_threads", 1)))
    if trivial:
        venv = ConstantCostVecEnv(cfg["n_envs"], max_episode_steps=cfg["max_episode_steps"],
                                  autoreset_mode="same_step", **env_kwargs_of(cfg))
        env = SB3VecEnv(venv)
        env.seed(cfg["seed"])
        env = VecMonitor(env)
    else:
        env = make_training_env(cfg)
    model = _build_model(cfg, env, None, None, 0)
    rollout = cfg["n_steps"] * cfg["n_envs"]
    best, best_cpu = 0.0, 0.0
    with use_threads(int(cfg.get("sim_threads", 1))):  # as chatter-gym train runs it
        model.learn(rollout, callback=PhysicsLogger())  # warm up torch and the kernel
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            model.learn(timesteps, callback=PhysicsLogger(), reset_num_timesteps=False)
            best = max(best, timesteps / (time.perf_counter() - t0))
            best_cpu = max(best_cpu, timesteps / (time.process_time() - c0))
    return best, best_cpu


def _cpu_us(f, n: int, repeats: int = 5) -> float:
    """Best of ``repeats`` of the CPU time of ``n`` calls of ``f``, per call, in microseconds."""
    best = math.inf
    for _ in range(repeats):
        c0 = time.process_time()
        for _ in range(n):
            f()
        best = min(best, (time.process_time() - c0) / n * 1e6)
    return best


def _quiet(callback):
    """An SB3 callback run outside a model: its records go nowhere."""
    callback.model = SimpleNamespace(logger=SimpleNamespace(record=lambda *args, **kwargs: None))
    return callback


def python_layer() -> None:
    """CPU microseconds of the Python layer: resets of k sub-envs, and the SB3 infos of one step."""
    from chatter_gym.envs.sb3 import _split

    venv = ChatteringVectorEnv(num_envs=16, autoreset_mode="same_step")
    venv.reset(seed=0)
    core = venv._core
    print(f"{'reset of k of 16 sub-envs (begin_reset)':<44}{'us':>9}{'us/sub-env':>12}")
    for k in (1, 4, 16):
        idx = np.arange(k)
        us = _cpu_us(lambda: core.begin_reset(idx), 60)
        print(f"  k = {k:<38}{us:9.1f}{us / k:12.1f}")
    venv.action_space.seed(0)
    _, _, _, _, info = venv.step(venv.action_space.sample())
    infos = _split(info, 16)

    def ppo_reads():  # what PPO's rollout reads of every sub-env's info each step
        for row in _split(info, 16):
            row.get("episode"), row.get("is_success")

    print(f"\nSB3 infos of one step, 16 sub-envs x {len(infos[0])} keys{'us':>13}")
    print(f"  {'_split (dict of arrays -> 16 InfoRows)':<42}{_cpu_us(lambda: _split(info, 16), 2000):9.1f}")
    print(f"  {'copy of the arrays ({k: v.copy()})':<42}{_cpu_us(lambda: {k: v.copy() for k, v in info.items()}, 2000):9.1f}")
    print(f"  {'_split and the reads of PPO':<42}{_cpu_us(ppo_reads, 2000):9.1f}")
    print(f"  {'_split, every row made a dict':<42}{_cpu_us(lambda: [r.to_dict() for r in _split(info, 16)], 500):9.1f}")
    # the floor of an eager _split (a dict per sub-env each step): the same dicts from rows already in Python
    keys, rows = list(infos[0]), [list(r.values()) for r in infos]
    print(f"  {'the same dicts from Python rows (zip)':<42}{_cpu_us(lambda: [dict(zip(keys, r)) for r in rows], 2000):9.1f}")

    from agents.callbacks import PhysicsLogger
    from chatter_gym.envs.sb3 import make_sb3_vec_env

    env = make_sb3_vec_env(16, seed=0)
    env.reset()
    rng = np.random.default_rng(0)
    lo, hi = env.action_space.low, env.action_space.high
    rollout = [env.step(rng.uniform(lo, hi, (16, *lo.shape)))[3] for _ in range(64)]
    logger = _quiet(PhysicsLogger())

    def log_rollout():
        for infos in rollout:
            logger.locals = {"infos": infos}
            logger._on_step()
        logger._on_rollout_end()

    print(f"  {'PhysicsLogger, a rollout (64 steps), per timestep':<42}{_cpu_us(log_rollout, 20) / 1024:9.2f}")


class _PartTimer:
    """Exclusive wall time of wrapped callables: a call's time less that of the wrapped calls inside it."""

    def __init__(self):
        self.exclusive: dict[str, float] = {}
        self._inner: list[float] = []

    def wrap(self, owner, name: str, label: str) -> None:
        f = getattr(owner, name)
        timer = self
        self.exclusive.setdefault(label, 0.0)

        @functools.wraps(f)
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            timer._inner.append(0.0)
            try:
                return f(*args, **kwargs)
            finally:
                inner = timer._inner.pop()
                dt = time.perf_counter() - t0
                timer.exclusive[label] += dt - inner
                if timer._inner:
                    timer._inner[-1] += dt

        setattr(owner, name, timed)


def breakdown(cfg: dict, vector_steps: int, ppo_steps: int) -> None:
    """Where one timestep of PPO on the recipe's env goes: each part's exclusive wall time per sub-env
    step under random actions, beside PPO's own time per timestep on the constant-cost env."""
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.callbacks import PhysicsLogger
    from agents.training import make_training_env
    from chatter_gym.envs import core, sb3
    from chatter_gym.sim import batch

    ppo_us = 1e6 / bench_ppo(cfg, ppo_steps, trivial=True, repeats=2)[0]  # before any wrapper exists
    timer = _PartTimer()
    for owner, name, label in (
            (batch, "run_kernel", "kernel (the numba call)"),
            (batch, "chattering_metrics", "metrics from the kernel's sums"),
            (batch.LoopBatch, "advance", "LoopBatch.advance, the rest"),
            (core.ChatteringCore, "_set_conditions", "resets: conditions, HB references"),
            (core.ChatteringCore, "begin_reset", "resets: the rest (new loops, gains)"),
            (core.ChatteringCore, "apply_actions", "actions -> gains"),
            (core.ChatteringCore, "advance", "ChatteringCore.advance, the rest"),
            (core.ChatteringCore, "outcome", "outcome (reward, info arrays)"),
            (core.ChatteringCore, "observe", "observe"),
            (ChatteringVectorEnv, "step", "vector env step, the rest (masks, autoreset)"),
            (sb3, "_split", "SB3 adapter: infos (_split)"),
            (sb3.SB3VecEnv, "step_wait", "SB3 adapter, the rest"),
            (VecMonitor, "step_wait", "VecMonitor")):
        timer.wrap(owner, name, label)
    env = make_training_env(cfg)
    env.reset()
    rng = np.random.default_rng(0)
    lo, hi = env.action_space.low, env.action_space.high
    logger = _quiet(PhysicsLogger())  # its rollout's end is timed with its steps
    with use_threads(int(cfg.get("sim_threads", 1))):
        for _ in range(20):  # warm up (the kernel compiled or loaded, the first resets)
            env.step(rng.uniform(lo, hi, (env.num_envs, *lo.shape)))
        for k in timer.exclusive:
            timer.exclusive[k] = 0.0
        callback = 0.0
        t0 = time.perf_counter()
        for step in range(1, vector_steps + 1):
            _, _, _, infos = env.step(rng.uniform(lo, hi, (env.num_envs, *lo.shape)))
            c0 = time.perf_counter()
            logger.locals = {"infos": infos}
            logger._on_step()
            if step % cfg["n_steps"] == 0 or step == vector_steps:
                logger._on_rollout_end()
            callback += time.perf_counter() - c0
        total = time.perf_counter() - t0
    per = 1e6 / (vector_steps * env.num_envs)  # s -> us per timestep (one sub-env step)
    parts = dict(timer.exclusive, **{"PhysicsLogger on the infos": callback})
    parts["the loop around env.step"] = total - sum(parts.values())
    env_us = total * per
    print(f"One timestep of {cfg['env_id']} (PPO recipe, {env.num_envs} sub-envs, sim_threads "
          f"{cfg.get('sim_threads', 1)}, random actions, {vector_steps} vector steps), exclusive wall time, "
          f"us per timestep:")
    for label, s in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"  {label:<48}{s * per:9.1f}{100 * s / total:7.1f} %")
    print(f"  {'env, all of it':<48}{env_us:9.1f}")
    print(f"  {'PPO itself (the constant-cost env, best of 2)':<48}{ppo_us:9.1f}")
    print(f"ratio PPO / (PPO + env) = {ppo_us / (ppo_us + env_us):.2f}; 0.7 needs the env within "
          f"{ppo_us * (1 / 0.7 - 1):.1f} us per timestep ({env_us / (ppo_us * (1 / 0.7 - 1)):.1f}x less)")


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
    p.add_argument("--ppo-envs", type=int, default=None, help="default: the recipe's n_envs")
    p.add_argument("--ppo-repeats", type=int, default=2)
    p.add_argument("--env-id", default=ENV_ID, help="whose training recipe (default %(default)s)")
    p.add_argument("--preset", default=None, help="a preset of that recipe (ppo.yml), e.g. study_asymmetric")
    p.add_argument("--sim-threads", type=int, default=None,
                   help="the recipe's sim_threads (the kernel's threads while PPO steps the env; default the recipe's, 1)")
    p.add_argument("--accuracy", action="store_true")
    p.add_argument("--python-layer", action="store_true", help="only the Python layer's figures (resets, SB3 infos)")
    p.add_argument("--breakdown", action="store_true", help="only where one env step of the recipe goes")
    a = p.parse_args()
    if a.python_layer:
        python_layer()
        return
    cfg = ppo_config(a.env_id, a.ppo_envs, a.preset)
    if a.sim_threads is not None:
        cfg["sim_threads"] = a.sim_threads
    if a.breakdown:
        breakdown(cfg, max(50, a.steps // 10), a.ppo_steps)
        return
    bench_vector(4, 8)  # compile / load the kernel before timing
    rows = [("single env", 1, bench_single(a.steps))]
    for n in (1, 16, 64):
        rows.append(("vector env", n, bench_vector(n, max(a.steps, 4 * n))))
    print(f"{'env':<28}{'num_envs':>9}{'env-steps/s':>14}{'ms/env-step':>13}")
    for name, n, sps in rows:
        print(f"{name:<28}{n:>9}{sps:>14.0f}{1e3 / sps:>13.3f}")
    chat, triv = [], []
    for r in range(a.ppo_repeats):  # interleaved, side by side: the machine is shared
        for trivial in ((False, True) if r % 2 == 0 else (True, False)):
            (triv if trivial else chat).append(bench_ppo(cfg, a.ppo_steps, trivial))
    recipe = a.env_id + (f", preset {a.preset}" if a.preset else "")
    print(f"\nPPO, the training recipe of {recipe} (agents/hyperparams/ppo.yml): {cfg['n_envs']} envs, "
          f"n_steps={cfg['n_steps']}, batch_size={cfg['batch_size']}, n_epochs={cfg['n_epochs']}, "
          f"torch_threads={cfg['torch_threads']}, sim_threads={cfg.get('sim_threads', 1)}; "
          f"timesteps/s, best of {a.ppo_repeats} (wall, CPU):")
    for name, rows in ((a.env_id, chat), ("constant-cost env", triv)):
        print(f"  {name:<22}{max(r[0] for r in rows):10.0f}{max(r[1] for r in rows):10.0f}")
    for j, what in ((0, "wall"), (1, "CPU")):
        ratios = ", ".join(f"{c[j] / t[j]:.2f}" for c, t in zip(chat, triv))
        best = max(c[j] for c in chat) / max(t[j] for t in triv)
        print(f"  {'ratio, ' + what:<22}{best:10.2f}   (target >= 0.7; per repetition {ratios})")
    if a.accuracy:
        med, worst = accuracy()
        print(f"\n|reward(32/16 steps per period) - reward(400/400)|: median {med:.1e}, max {worst:.1e}")


if __name__ == "__main__":
    main()
