"""The SB3 adapter's infos: one :class:`InfoRow` per sub-env, a mapping over the vector env's arrays
that reads as the dict SB3 expects; :func:`info_columns` gives a callback the same values as arrays."""

import copy
import json
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.callbacks import PhysicsLogger  # noqa: E402
from chatter_gym.envs.sb3 import InfoRow, SB3VecEnv, info_columns  # noqa: E402
from chatter_gym.envs.vector import ChatteringVectorEnv  # noqa: E402


def _steps(n_envs=4, steps=22, seed=5):
    """The adapter's (infos, dones) of ``steps`` random steps, through an episode end."""
    env = SB3VecEnv(ChatteringVectorEnv(num_envs=n_envs, max_episode_steps=10, autoreset_mode="same_step"))
    env.seed(seed)
    env.reset()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        env.step_async(rng.uniform(-1, 1, (n_envs,) + env.action_space.shape).astype(np.float32))
        _, _, done, infos = env.step_wait()
        out.append((infos, done))
    env.close()
    return out


@pytest.fixture(scope="module")
def steps():
    return _steps()


def test_a_row_reads_as_the_dict_sb3_expects(steps):
    seen_done = False
    obs_shape = ChatteringVectorEnv(1).single_observation_space.shape
    for infos, done in steps:
        for row, d in zip(infos, done):
            plain = row.to_dict()
            assert type(plain) is dict and plain == row and dict(row) == plain and len(row) == len(plain)
            assert type(row.copy()) is InfoRow and row.copy() == row
            assert list(row) == list(plain) and all(k in row for k in plain) and "nothing" not in row
            assert all(type(row[k]) is type(plain[k]) for k in plain)
            assert type(row["amplitude"]) is float and type(row["sta"]) is bool
            assert ("terminal_observation" in row) == bool(d)
            if d:
                seen_done = True
                assert row["terminal_observation"].shape == obs_shape
                assert isinstance(row["TimeLimit.truncated"], bool)
    assert seen_done


def test_a_row_is_a_mutable_mapping_of_its_own():
    (infos, _), = _steps(steps=1)
    a, b = infos[0], infos[1]
    before_b = b.to_dict()
    a["episode"] = {"r": 1.0}
    a["amplitude"] = -1.0
    del a["power"]
    assert a["episode"] == {"r": 1.0} and a["amplitude"] == -1.0 and "power" not in a and a.get("power", 7) == 7
    with pytest.raises(KeyError):
        a["power"]
    with pytest.raises(KeyError):
        del a["power"]
    assert b == before_b  # the rows share the arrays, not what is assigned to one
    plain, twin = a.to_dict(), a.copy()
    plain["amplitude"] = 3.0
    twin["amplitude"] = 4.0
    del twin["episode"]
    assert a["amplitude"] == -1.0 and "episode" in a and twin["amplitude"] == 4.0 and "episode" not in twin
    assert pickle.loads(pickle.dumps(a)) == a
    deep = copy.deepcopy(a)
    deep["amplitude"] = 5.0
    assert deep == {**plain, "amplitude": 5.0} and a["amplitude"] == -1.0
    assert eval(repr(a), {"inf": np.inf}) == a  # the repr of its dict
    json.dumps(a.to_dict())  # a plain dict serialises
    with pytest.raises(TypeError):
        json.dumps(a)  # the row itself is refused, not written as {}


def test_a_masked_key_is_not_in_its_row():
    info = {"a": np.array([1.0, 2.0]), "_a": np.array([True, False]), "b": np.array([3, 4]),
            "_b": np.array([True, True])}
    from chatter_gym.envs.sb3 import _split

    r0, r1 = _split(info, 2)
    assert dict(r0) == {"a": 1.0, "b": 3} and dict(r1) == {"b": 4} and type(r1["b"]) is int
    assert r1.get("a") is None and "a" not in r1 and len(r1) == 1
    cols = info_columns([r0, r1, {"a": 7}], ["a", "b", "_a"])
    assert cols["a"][0] == 1.0 and np.isnan(cols["a"][1]) and cols["a"][2] == 7.0
    assert cols["b"][:2].tolist() == [3.0, 4.0] and np.isnan(cols["b"][2]) and np.isnan(cols["_a"]).all()


def test_info_columns_are_the_rows_values(steps):
    keys = PhysicsLogger._READ + ("not_a_key",)
    rows = [row for infos, _ in steps for row in infos]  # every step's rows at once, two infos a done step
    cols = info_columns(rows, keys)
    for k in PhysicsLogger._READ:
        assert cols[k].tolist() == [float(row[k]) for row in rows], k
    assert np.isnan(cols["not_a_key"]).all()
    assert any("terminal_observation" in row for row in rows)  # assigned to the rows, not in keys: the arrays
    (infos, _), = _steps(steps=1)
    infos[2]["k1"] = 0.5  # assigned in a row: read from the row
    assert info_columns(infos, ["k1"])["k1"][2] == 0.5
    assert info_columns(infos, ["k1"])["k1"][1] == infos[1]["k1"]


class _Records:
    def __init__(self):
        self.records = [{}]

    def record(self, key, value, exclude=None):
        self.records[-1][key] = value


def _logged(rollout):
    cb = PhysicsLogger()
    cb.model = SimpleNamespace(logger=_Records(), num_timesteps=0)
    for infos in rollout:
        cb.locals = {"infos": infos}
        cb.on_step()
    cb.on_rollout_end()
    return cb.model.logger.records[0]


def test_the_logger_reads_the_arrays_as_it_reads_the_rows():
    rollout = [infos for infos, _ in _steps(steps=22, seed=9)]
    fast = _logged(rollout)
    slow = _logged([[row.to_dict() for row in infos] for infos in rollout])  # plain dicts: row by row
    assert set(fast) == set(slow) and len(fast) >= 8
    for k in slow:
        assert fast[k] == pytest.approx(slow[k], rel=1e-15, abs=0), k
    assert InfoRow is type(rollout[0][0])
