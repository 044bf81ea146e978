"""The env's Python layer, vectorised: a reset of k sub-envs, the batched gains -> actions map and
the SB3 adapter's infos give, bit for bit, what the per-sub-env path through the public scalar
APIs gives (the reference below: one condition, one design_sta pair, one controller object, one
LoopBatch row at a time)."""

import math

import numpy as np
import pytest

from chatter_gym.designs import K2_FACTOR, LEVANT_C1, M_FACTOR
from chatter_gym.envs import ActionMap, ChatteringVectorEnv
from chatter_gym.envs.config import make_config
from chatter_gym.envs.core import ChatteringCore
from chatter_gym.envs.sb3 import _split
from chatter_gym.envs.vector import _with_masks
from chatter_gym.hb import design_sta
from chatter_gym.hb.reward import hb_reward_rule_picks_sta
from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.sim import LoopBatch

BATCH_ARRAYS = ("A", "Bu", "Bf", "C", "Cu", "Du", "X", "state_bounds", "ctrl", "dist", "dt", "modes", "marks", "t",
                "nx", "diverged")
CORE_ARRAYS = ("mu", "alpha", "Omega", "phase", "A_ref", "P_ref", "T", "k1", "k2", "M", "sta", "rule_sta",
               "prev_action")


def _reference_reset(cfg, rngs, options=None):
    """The reset of every sub-env one at a time, through the public scalar APIs: its core arrays and batch."""
    out = {k: [] for k in CORE_ARRAYS}
    loops, ctrls, dists, x0, dts, v0 = [], [], [], [], [], []
    for rng in rngs:
        c = cfg.sampler.sample(rng, options)
        mu, alpha, Omega, phase = c["mu"], c["alpha"], c["Omega"], c["phase"]
        Delta = alpha * Omega
        dA = design_sta(Delta, mu=mu, objective="amplitude")
        dP = design_sta(Delta, mu=mu, objective="power")
        Tc = 2 * math.pi / dA.frequency
        dt = min(Tc / cfg.steps_per_period, 2 * math.pi / Omega / cfg.steps_per_disturbance_period)
        a = cfg.disturbance_scale * alpha
        if cfg.controller == "fosmc":
            ctrl, v = FirstOrderSMC(M_FACTOR * alpha), 0.0
        else:
            ctrl, v = SuperTwisting(LEVANT_C1 * math.sqrt(Delta), K2_FACTOR * Delta), -a * math.sin(phase)
        residual = cfg.actions == "residual"
        rule_sta = True
        if residual and cfg.observation != "measured":
            rule_sta = hb_reward_rule_picks_sta(mu, alpha, Delta, cfg.action_map.rule_c1, cfg.w_amplitude,
                                                cfg.w_power)
        action = cfg.action_map.gains_to_action(ctrl, alpha, Delta, **({"rule_sta": rule_sta} if residual else {}))
        sta = isinstance(ctrl, SuperTwisting)
        for k, value in (("mu", mu), ("alpha", alpha), ("Omega", Omega), ("phase", phase), ("A_ref", dA.amplitude),
                         ("P_ref", dP.power), ("T", cfg.periods * Tc), ("k1", ctrl.k1 if sta else 0.0),
                         ("k2", ctrl.k2 if sta else 0.0), ("M", 0.0 if sta else ctrl.M), ("sta", sta),
                         ("rule_sta", rule_sta), ("prev_action", action)):
            out[k].append(value)
        loops.append(Loop.second_order_actuator(mu))
        ctrls.append(ctrl)
        dists.append(Disturbance(a, Omega, phase))
        x0.append(c.get("sigma0", c["sigma0_factor"] * dA.amplitude))
        dts.append(dt)
        v0.append(v)
    arrays = {k: np.array(v, dtype=bool if k in ("sta", "rule_sta") else float) for k, v in out.items()}
    return arrays, LoopBatch(loops, ctrls, dists, x0=np.array(x0), dt=np.array(dts), v0=np.array(v0))


def _bits(x):
    x = np.asarray(x)
    return x.dtype.str, x.shape, x.tobytes()


@pytest.mark.parametrize("kwargs", [{}, {"controller": "fosmc"}, {"controller": "hybrid", "disturbance_scale": 0.5},
                                    {"controller": "hybrid", "actions": "residual"},
                                    {"controller": "hybrid", "actions": "residual", "observation": "measured"}])
def test_a_vectorised_reset_is_bit_for_bit_the_per_sub_env_one(kwargs):
    cfg = make_config(**kwargs)
    n = 7
    core = ChatteringCore(cfg, n)
    core.rngs = [np.random.default_rng(100 + i) for i in range(n)]
    core.begin_reset(np.arange(n))
    ref, batch = _reference_reset(cfg, [np.random.default_rng(100 + i) for i in range(n)])
    assert {k: _bits(getattr(core, k)) for k in CORE_ARRAYS} == {k: _bits(ref[k]) for k in CORE_ARRAYS}
    assert {k: _bits(getattr(core.batch, k)) for k in BATCH_ARRAYS} == {k: _bits(getattr(batch, k))
                                                                        for k in BATCH_ARRAYS}


def test_a_partial_reset_writes_only_its_rows_as_the_reference_does():
    cfg = make_config(controller="hybrid")
    core = ChatteringCore(cfg, 5)
    core.rngs = [np.random.default_rng(i) for i in range(5)]
    core.begin_reset(np.arange(5))
    before = {k: np.array(getattr(core.batch, k)) for k in BATCH_ARRAYS}
    rows = np.array([1, 3])
    core.rngs[1], core.rngs[3] = np.random.default_rng(41), np.random.default_rng(43)
    core.begin_reset(rows, options={"Omega": 7.0})
    ref, batch = _reference_reset(cfg, [np.random.default_rng(41), np.random.default_rng(43)], {"Omega": 7.0})
    assert {k: _bits(getattr(core, k)[rows]) for k in CORE_ARRAYS} == {k: _bits(ref[k]) for k in CORE_ARRAYS}
    for k in ("X", "ctrl", "dist", "dt", "modes", "A", "C"):
        assert _bits(getattr(core.batch, k)[rows]) == _bits(getattr(batch, k)), k
        others = np.setdiff1d(np.arange(5), rows)
        assert _bits(getattr(core.batch, k)[others]) == _bits(before[k][others]), k


def test_a_reset_refuses_a_condition_beyond_the_step_budget_before_changing_the_sub_envs():
    core = ChatteringCore(make_config(), 2)
    core.rngs = [np.random.default_rng(0), np.random.default_rng(1)]
    core.begin_reset([0, 1])
    state = {k: np.array(getattr(core, k)) for k in CORE_ARRAYS}
    with pytest.raises(ValueError, match=r"condition mu=.*Omega=1e\+20 .*kernel steps, more than 2e\+08"):
        core.begin_reset([0, 1], options={"Omega": 1e20})
    assert {k: _bits(getattr(core, k)) for k in CORE_ARRAYS} == {k: _bits(v) for k, v in state.items()}


@pytest.mark.parametrize("family", ["sta", "fosmc", "hybrid"])
def test_gains_to_actions_gives_the_rows_of_gains_to_action(family):
    amap, rng = ActionMap(family), np.random.default_rng(7)
    n = 64
    sta = np.full(n, family == "sta") if family != "hybrid" else rng.random(n) < 0.5
    k1, k2, M = np.exp(rng.uniform(-6, 6, (3, n)))
    delta, Delta = np.exp(rng.uniform(-3, 3, (2, n)))
    rows = amap.gains_to_actions(sta, k1, k2, M, delta, Delta)
    ref = np.stack([amap.gains_to_action(SuperTwisting(k1[i], k2[i]) if sta[i] else FirstOrderSMC(M[i]), delta[i],
                                         Delta[i]) for i in range(n)])
    assert rows.dtype == np.float32 and _bits(rows) == _bits(ref)
    assert _bits(amap.gains_to_actions(sta[:1], k1[0], k2[0], M[0], delta[0], Delta[0])) == _bits(ref[:1])


def test_gains_to_actions_refuses_what_gains_to_action_refuses():
    with pytest.raises(ValueError, match="FOSMC cannot be applied by the 'sta' family"):
        ActionMap("sta").gains_to_actions([True, False], 1.0, 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="STA cannot be applied by the 'fosmc' family"):
        ActionMap("fosmc").gains_to_actions([True], 1.0, 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="Delta must be finite and > 0"):
        ActionMap("sta").gains_to_actions([True], 1.0, 1.0, 0.0, 1.0, -1.0)


def test_residual_gains_to_actions_gives_the_rows_of_gains_to_action():
    cfg = make_config(controller="hybrid", actions="residual")
    amap, rng = cfg.action_map, np.random.default_rng(3)
    n = 32
    sta, rule = rng.random(n) < 0.5, rng.random(n) < 0.5
    k1, k2, M = np.exp(rng.uniform(-2, 2, (3, n)))
    delta, Delta = np.exp(rng.uniform(-1, 1, (2, n)))
    rows = amap.gains_to_actions(sta, k1, k2, M, delta, Delta, rule_sta=rule)
    ref = np.stack([amap.gains_to_action(SuperTwisting(k1[i], k2[i]) if sta[i] else FirstOrderSMC(M[i]), delta[i],
                                         Delta[i], rule[i]) for i in range(n)])
    assert _bits(rows) == _bits(ref)


def _reference_split(info, n):
    """SB3's list of per-env dicts, one entry at a time."""
    out = [{} for _ in range(n)]
    for k, v in info.items():
        if k.startswith("_") or k in ("final_obs", "final_info"):
            continue
        mask = info.get("_" + k, np.ones(n, bool))
        for i in range(n):
            if mask[i]:
                x = v[i]
                out[i][k] = x.item() if hasattr(x, "item") else x
    return out


def test_the_sb3_infos_are_the_entries_of_the_vector_info():
    venv = ChatteringVectorEnv(num_envs=4, autoreset_mode="same_step")
    venv.reset(seed=3)
    venv.action_space.seed(3)
    seen_final = False
    for _ in range(22):  # through an episode end: final_info
        *_, info = venv.step(venv.action_space.sample())
        for d in (info, info.get("final_info", info)):
            got, want = _split(d, 4), _reference_split(d, 4)
            assert got == want
            assert all(type(got[i][k]) is type(want[i][k]) for i in range(4) for k in want[i])
        seen_final |= "final_info" in info
    assert seen_final
    info = dict(info, extra=np.arange(4.0), _extra=np.array([False, True, False, True]))
    got = _split(info, 4)
    assert got == _reference_split(info, 4) and "extra" not in got[0] and got[3]["extra"] == 3.0


def test_each_mask_is_its_own_array():
    info = _with_masks({"a": np.zeros(3), "b": np.zeros(3), "c": np.zeros(2), "_d": np.zeros(3, bool),
                        "d": np.zeros(3)})
    assert [list(info[k]) for k in ("_a", "_b", "_c", "_d")] == [[True] * 3, [True] * 3, [True] * 2, [False] * 3]
    info["_a"][0] = False
    assert info["_b"].all() and not np.shares_memory(info["_a"], info["_b"])


def test_out_of_scale_warm_up_gains_are_refused_as_the_controllers_refuse_them():
    from chatter_gym.envs.core import _check_gains

    _check_gains(np.array([True, False]), np.array([1.0, 0.0]), np.array([2.0, 0.0]), np.array([0.0, 3.0]))
    with pytest.raises(ValueError, match=r"^k2 must be 0 or in \[1e-50, 1e\+50\].*got 2e\+50$"):
        _check_gains(np.array([True, True]), np.array([1.0, 1.0]), np.array([1.0, 2e50]), np.zeros(2))
    with pytest.raises(ValueError, match=r"^M must be in \[1e-50, 1e\+50\].*got 2e\+50$"):
        _check_gains(np.array([False]), np.zeros(1), np.zeros(1), np.array([2e50]))
