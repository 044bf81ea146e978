"""Seeded single- and vector-env rollouts (STA, hybrid, FOSMC measured, drift; gym.make), saved to
an .npz, and a bit-for-bit comparison of two such files: a refactor's evidence that it changed no
number (not a test; run it from each checkout with its own PYTHONPATH).

    PYTHONPATH=OLD python benchmarks/seeded_rollouts.py old.npz
    python benchmarks/seeded_rollouts.py new.npz
    python benchmarks/seeded_rollouts.py --compare old.npz new.npz
"""

import sys

import gymnasium as gym
import numpy as np

import chatter_gym  # noqa: F401
from chatter_gym.envs import ChatteringEnv, ChatteringVectorEnv

INFO = ("amplitude", "frequency", "power", "k1", "k2", "M", "mu", "t")


def run_single(out, tag, steps=45, **kw):
    env = ChatteringEnv(**kw)
    env.action_space.seed(1)
    obs, _ = env.reset(seed=7)
    o, r, inf = [obs], [], []
    for _ in range(steps):
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
        o.append(obs)
        r.append(rew)
        inf.append([float(info[k]) for k in INFO])
        if term or trunc:
            obs, _ = env.reset()
            o.append(obs)
    out[tag + "_obs"], out[tag + "_rew"], out[tag + "_info"] = np.array(o), np.array(r), np.array(inf)


def run_vec(out, tag, n=6, steps=45, **kw):
    venv = ChatteringVectorEnv(num_envs=n, **kw)
    venv.action_space.seed(2)
    obs, _ = venv.reset(seed=11)
    o, r = [obs], []
    for _ in range(steps):
        obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
        o.append(obs)
        r.append(rew)
    out[tag + "_obs"], out[tag + "_rew"] = np.array(o), np.array(r)


def run_registered(out, steps=25):
    env = gym.make("Chattering-v0")
    env.action_space.seed(3)
    env.reset(seed=5)
    rs = []
    for _ in range(steps):
        _, rew, term, trunc, _ = env.step(env.action_space.sample())
        rs.append(rew)
        if term or trunc:
            env.reset()
    out["gym_make_rew"] = np.array(rs)


def main(path: str) -> None:
    out: dict[str, np.ndarray] = {}
    run_single(out, "single_sta")
    run_single(out, "single_hybrid", controller="hybrid")
    run_single(out, "single_fosmc_meas", controller="fosmc", observation="measured")
    run_single(out, "single_drift", drift=0.2)
    run_vec(out, "vec_sta")
    run_vec(out, "vec_hybrid", controller="hybrid", observation="measured")
    run_vec(out, "vec_drift", drift=0.2, controller="hybrid")
    run_registered(out)
    np.savez(path, **out)
    print("saved", path, {k: v.shape for k, v in out.items()})


def compare(path_a: str, path_b: str) -> bool:
    a, b = np.load(path_a), np.load(path_b)
    bad = sorted(set(a.files) ^ set(b.files)) + [k for k in a.files if k in b.files and not (
        a[k].shape == b[k].shape and a[k].tobytes() == b[k].tobytes())]
    print(f"{len(a.files)} arrays, {sum(a[k].size for k in a.files)} numbers; bit-identical: {not bad}; differ: {bad}")
    return not bad


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        sys.exit(0 if compare(sys.argv[2], sys.argv[3]) else 1)
    main(sys.argv[1])
