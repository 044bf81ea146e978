"""Fuzz suite over the env: ``gym.make`` kwargs, ``reset`` options and ``step`` actions.
Contract: a ValueError (naming the argument) at construction or reset, or observations inside the
space and finite rewards on every step; a NaN action is a ValueError, other actions are clipped."""

import gymnasium as gym
import numpy as np
import pytest
from fuzz_strategies import FUZZ, NUMBERS
from hypothesis import given
from hypothesis import strategies as st

import chatter_gym  # noqa: F401
from chatter_gym.envs import VARIANTS

PAIRS = st.one_of(st.tuples(NUMBERS, NUMBERS), st.sampled_from([(1e-3, 1e-1), (1.0, 100.0), (1.1, 8.0), "x", None]))
KWARGS = st.fixed_dictionaries({}, optional={
    "controller": st.sampled_from(["sta", "fosmc", "hybrid", "residual", "pid"]), "residual_scale": NUMBERS,
    "actions": st.sampled_from(["absolute", "residual", "x"]),
    "observation": st.sampled_from(["full", "measured", "x"]),
    "mu_range": PAIRS, "alpha_range": PAIRS, "Omega_range": PAIRS, "c2_range": PAIRS,
    "drift": NUMBERS, "disturbance_scale": NUMBERS, "w_amplitude": NUMBERS,
    "periods": st.one_of(st.integers(-2, 40), NUMBERS), "sigma_bound": NUMBERS,
})
OPTIONS = st.one_of(st.none(), st.dictionaries(st.sampled_from(["mu", "alpha", "Omega", "phase", "sigma0", "bogus"]),
                                               NUMBERS, max_size=2), st.sampled_from(["mu", 1.0]))


@FUZZ
@given(env_id=st.sampled_from(sorted(VARIANTS)), kwargs=KWARGS, options=OPTIONS, seed=st.integers(0, 2**16),
       actions=st.lists(st.lists(NUMBERS, min_size=4, max_size=4), min_size=1, max_size=3))
def test_env_answers_or_refuses(env_id, kwargs, options, seed, actions, no_hang):
    no_hang()
    try:
        env = gym.make(env_id, **kwargs)
    except ValueError:
        return
    try:
        obs, info = env.reset(seed=seed, options=options)
    except ValueError:
        return
    assert env.observation_space.contains(obs)
    dim = env.action_space.shape[0]
    for a in actions:
        a = np.asarray(a[:dim], dtype=np.float32)
        if np.isnan(a).any():
            with pytest.raises(ValueError, match="finite"):
                env.step(a)
            continue
        obs, reward, terminated, truncated, info = env.step(a)
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        if terminated or truncated:
            break
