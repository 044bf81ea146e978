"""PhysicsLogger writes the gains applied (k1, k2 over the STA's steps, M over the FOSMC's) beside the
physics, per rollout, checked against the env's own action -> gains map on real steps."""

import math
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import chatter_gym  # noqa: E402,F401 - registers the ids
from agents.callbacks import PhysicsLogger  # noqa: E402


class RecordingLogger:
    def __init__(self):
        self.records: list[dict[str, float]] = [{}]

    def record(self, key, value, exclude=None):
        self.records[-1][key] = value


def _rollout(cb, infos):
    """What SB3 does in one rollout: ``_on_step`` with each step's infos, then ``_on_rollout_end``."""
    for info in infos:
        cb.locals = {"infos": [info]}
        cb.on_step()
    cb.on_rollout_end()
    cb.model.logger.records.append({})


def test_the_logged_gains_are_the_applied_gains_per_family():
    env = gym.make("ChatteringHybrid-v0", max_episode_steps=10)
    amap = env.unwrapped.action_map
    env.reset(seed=3, options={"mu": 0.02, "alpha": 1.0, "Omega": 4.0})
    # two STA steps and one FOSMC step (first coordinate: the family; then c1, c2; then m)
    actions = [np.array(a, np.float32) for a in ([1, -0.5, 0.2, 0], [1, 0.3, -0.4, 0], [-1, 0, 0, 0.6])]
    infos, expected = [], {}
    for a in actions:
        info = env.step(a)[-1]
        infos.append(info)
        ctrl = amap.action_to_gains(a, info["delta"], info["Delta"])  # the map itself, not the info
        if a[0] > 0:
            expected.setdefault("k1", []).append(ctrl.k1)
            expected.setdefault("k2", []).append(ctrl.k2)
            expected.setdefault("c1", []).append(ctrl.k1 / math.sqrt(info["Delta"]))
            expected.setdefault("c2", []).append(ctrl.k2 / info["Delta"])
        else:
            expected.setdefault("M", []).append(ctrl.M)
            expected.setdefault("m", []).append(ctrl.M / info["delta"])
    env.close()
    assert [bool(i["sta"]) for i in infos] == [True, True, False]

    cb = PhysicsLogger()
    cb.model = SimpleNamespace(logger=RecordingLogger(), num_timesteps=0)
    _rollout(cb, infos)
    _rollout(cb, infos[:2])  # the STA alone: no M written for that rollout
    first, second = cb.model.logger.records[:2]
    for k, values in expected.items():
        assert first[f"gains/{k}"] == pytest.approx(np.mean(values), rel=1e-12), k
    assert first["physics/sta_fraction"] == pytest.approx(2 / 3)
    assert "gains/M" not in second and "gains/m" not in second
    assert second["gains/k1"] == pytest.approx(np.mean(expected["k1"]), rel=1e-12)
    # the scaled gains are the action's coefficients: inside the action map's ranges
    assert amap.c1_range[0] <= first["gains/c1"] <= amap.c1_range[1]
    assert amap.m_range[0] <= first["gains/m"] <= amap.m_range[1]
