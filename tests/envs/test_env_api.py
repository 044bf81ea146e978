"""Chattering-v0 API: checkers, spaces, seeding, pickling, argument validation, render."""

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401  (registers Chattering-v0)
from chatter_gym.envs import ActionMap, ChatteringEnv, ChatteringVectorEnv, squash_log, unsquash_log
from chatter_gym.params import FirstOrderSMC, SuperTwisting

FAMILIES = ("sta", "fosmc", "hybrid")
MODES = ("full", "measured")
COND = {"mu": 0.01, "alpha": 1.0, "Omega": 10.0}


@pytest.mark.parametrize("controller", FAMILIES)
@pytest.mark.parametrize("observation", MODES)
def test_gymnasium_and_sb3_checkers_pass_without_warnings(controller, observation):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check(ChatteringEnv(controller=controller, observation=observation), skip_render_check=True)
        sb3_check(ChatteringEnv(controller=controller, observation=observation), warn=True)


def test_make_and_make_vec_use_the_registered_entry_points():
    env = gym.make("Chattering-v0", controller="fosmc")
    assert isinstance(env.unwrapped, ChatteringEnv) and env.spec.max_episode_steps == 20
    venv = gym.make_vec("Chattering-v0", num_envs=3, observation="measured")
    assert isinstance(venv.unwrapped, ChatteringVectorEnv) and venv.num_envs == 3
    assert venv.unwrapped.max_episode_steps == 20 and "autoreset_mode" in venv.metadata


def test_time_limit_truncates_and_never_terminates():
    env = gym.make("Chattering-v0")
    env.reset(seed=3, options=COND)
    a = env.unwrapped.gains_to_action(SuperTwisting.classical(10.0))
    flags = [env.step(a)[2:4] for _ in range(20)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_seeded_runs_are_identical_and_seeds_differ():
    def run(seed):
        env = ChatteringEnv(controller="hybrid", observation="measured")
        env.action_space.seed(seed)
        out = [env.reset(seed=seed)[0]]
        for _ in range(5):
            out.append(env.step(env.action_space.sample())[0])
        return np.array(out)
    assert np.array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


def test_pickle_round_trip_continues_the_same_trajectory():
    env = ChatteringEnv(observation="measured", drift=0.05)
    env.reset(seed=5)
    env.step(np.array([0.2, -0.3], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.array([-0.5, 0.4], np.float32)
    r1, r2 = env.step(a), clone.step(a)
    assert np.array_equal(r1[0], r2[0]) and r1[1] == r2[1] and r1[4] == r2[4]


@pytest.mark.parametrize("controller", FAMILIES)
def test_gains_action_maps_are_inverse_and_contain_the_paper_designs(controller):
    am = ActionMap(controller)
    delta, Delta = 1.3, 13.0
    designs = [FirstOrderSMC(1.1 * delta), FirstOrderSMC(0.5 * delta)] if controller != "sta" else []
    if controller != "fosmc":
        designs += [SuperTwisting(c1 * math.sqrt(Delta), c2 * Delta)
                    for c1, c2 in [(1.5, 1.1), (2.127, 1.1), (1.504, 1.1), (1.5, 0.5)]]
    for g in designs:
        a = am.gains_to_action(g, delta, Delta)
        gains_part = a[1:] if controller == "hybrid" else a  # hybrid a[0] is the +-1 selector
        assert a.dtype == np.float32 and np.all(np.abs(gains_part) < 1)  # strictly inside the box
        back = am.action_to_gains(a, delta, Delta)
        assert type(back) is type(g)
        for f in ("k1", "k2", "M"):
            if hasattr(g, f):
                assert getattr(back, f) == pytest.approx(getattr(g, f), rel=1e-6)


def test_observation_squash_is_total_and_invertible():
    x = np.array([0.0, 1e-300, 1e-3, 1.0, 1e300, np.inf])
    o = squash_log(x, "amplitude")
    assert np.all(np.isfinite(o)) and o[0] == -1 and o[-1] == 1 and np.all(np.diff(o) >= 0)
    assert unsquash_log(squash_log(0.0123, "mu"), "mu") == pytest.approx(0.0123, rel=1e-9)


@pytest.mark.parametrize("kwargs, name", [
    ({"controller": "pid"}, "controller"), ({"observation": "all"}, "observation"),
    ({"mu_range": (0.1, 0.01)}, "mu_range"), ({"alpha_range": (0.0, 1.0)}, "alpha_range"),
    ({"Omega_range": "x"}, "Omega_range"), ({"drift": -1}, "drift"),
    ({"disturbance_scale": 2}, "disturbance_scale"), ({"w_amplitude": -1}, "w_amplitude"),
    ({"w_amplitude": 0, "w_power": 0}, "w_amplitude"), ({"c1_range": (1, math.inf)}, "c1_range"),
    ({"periods": 2}, "periods"), ({"settle_periods": 15}, "settle_periods"),
    ({"steps_per_period": 4.5}, "steps_per_period"), ({"sigma_bound": 0}, "sigma_bound"),
    ({"divergence_penalty": math.nan}, "divergence_penalty"), ({"render_mode": "gif"}, "render_mode"),
])
def test_bad_constructor_arguments_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ChatteringEnv(**kwargs)


def test_bad_vector_and_reset_arguments_raise_value_error():
    with pytest.raises(ValueError, match="num_envs"):
        ChatteringVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        ChatteringVectorEnv(2, autoreset_mode="sometimes")
    env = ChatteringEnv()
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options={"beta": 1.0})
    with pytest.raises(ValueError, match="mu"):
        env.reset(seed=0, options={"mu": -1.0})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))


def test_render_rgb_array_shows_the_last_interval():
    env = ChatteringEnv(render_mode="rgb_array")
    env.reset(seed=0, options=COND)
    env.step(np.zeros(2, np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 0
    env.close()


def test_signature_lists_every_env_config_field_with_its_default():
    import dataclasses
    import inspect

    from chatter_gym.envs import EnvConfig

    want = [(f.name, f.default) for f in dataclasses.fields(EnvConfig) if f.init]
    for cls, leading in ((ChatteringEnv, ["render_mode"]),
                         (ChatteringVectorEnv, ["num_envs", "max_episode_steps", "autoreset_mode", "render_mode"])):
        params = list(inspect.signature(cls).parameters.values())
        assert [p.name for p in params[:len(leading)]] == leading
        keywords = params[len(leading):]
        assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in keywords)
        assert [(p.name, p.default) for p in keywords] == want
    assert [n for n, _ in want[:3]] == ["controller", "actions", "observation"]
    assert dict(want)["controller"] == "sta" and dict(want)["actions"] == "absolute"


def test_actions_residual_needs_the_hybrid_family():
    for family in ("sta", "fosmc"):
        with pytest.raises(ValueError, match=r"actions='residual' needs controller='hybrid'.*controller='hybrid', "
                                             r"actions='residual'"):
            ChatteringEnv(controller=family, actions="residual")
    with pytest.raises(ValueError, match="actions must be one of"):
        ChatteringEnv(actions="delta")
    env = ChatteringEnv(controller="hybrid", actions="residual")
    assert env.action_space.shape == (4,) and env.config.actions == "residual"


def test_recorded_controller_residual_reads_as_hybrid_with_residual_actions():
    from chatter_gym.envs import EnvConfig

    # the spelling of the published study's reports (models/study/*/compare/compare.json env_kwargs)
    old = EnvConfig(controller="residual", c2_range=(1.1, 8.0), m_range=(1.1, 8.0))
    new = EnvConfig(controller="hybrid", actions="residual", c2_range=(1.1, 8.0), m_range=(1.1, 8.0))
    assert old == new and (old.controller, old.actions) == ("hybrid", "residual")
    assert old.action_map == new.action_map
