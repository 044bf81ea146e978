"""PPO training end to end with a tiny network: save, load, evaluate, reproduce, resume, CLI."""

import shlex

import numpy as np
import pytest
import torch
import yaml

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402

from agents.callbacks import make_pinned_vec_env  # noqa: E402
from agents.training import load_config, load_model, train  # noqa: E402

TINY = dict(preset="tiny", timesteps=256, n_envs=2, hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                                                 "checkpoint_freq": 128, "eval_freq": 128})
COND = [{"mu": 0.01, "alpha": 1.0, "Omega": 10.0}, {"mu": 0.05, "alpha": 1.0, "Omega": 50.0}]


def _params(model):
    return [p.detach().clone() for p in model.policy.parameters()]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    path = train(seed=3, out_dir=out, **TINY)
    return out, path


def test_train_saves_everything(run):
    out, path = run
    assert path == out / "model.zip" and path.exists()
    for name in ("config.yml", "args.yml", "command.txt"):
        assert (out / name).stat().st_size > 0
    assert sorted(p.name for p in (out / "checkpoints").glob("*.zip")) == ["ppo_128_steps.zip", "ppo_256_steps.zip"]
    ev = np.load(out / "eval" / "evaluations.npz")
    assert list(ev["timesteps"]) == [128, 256]
    assert ev["results"].shape == (2, len(load_config(out)["eval_conditions"]))  # one episode per pinned condition
    args = yaml.safe_load((out / "args.yml").read_text())
    assert args["seed"] == 3 and args["preset"] == "tiny"


def test_load_and_evaluate(run):
    out, _ = run
    model, cfg = load_model(out)
    assert cfg["seed"] == 3 and cfg["policy_kwargs"]["net_arch"] == [8]
    assert model.action_space.shape == (4,)  # the hybrid family of the shipped config
    env = make_pinned_vec_env(COND, seed=0, max_episode_steps=cfg["max_episode_steps"], **cfg["env_kwargs"])
    rewards, lengths = evaluate_policy(model, env, n_eval_episodes=len(COND), return_episode_rewards=True)
    n = cfg["max_episode_steps"]  # the shipped config's training episodes
    assert lengths == [n, n] and np.all(np.isfinite(rewards))
    again, _ = evaluate_policy(model, env, n_eval_episodes=len(COND), return_episode_rewards=True)
    assert again == rewards  # pinned conditions and seeds: the evaluation is the same experiment


def test_saved_config_reproduces_the_run(run, tmp_path):
    out, _ = run
    cfg = load_config(out)
    rerun = train(preset=None, seed=cfg["seed"], out_dir=tmp_path / "rerun",
                  hyperparams={k: v for k, v in cfg.items() if k not in ("env_id", "preset", "seed")})
    a, b = load_model(out)[0], load_model(rerun)[0]
    assert all(torch.equal(x, y) for x, y in zip(_params(a), _params(b)))
    assert load_config(rerun) == {**cfg, "preset": None}
    other = train(seed=4, out_dir=tmp_path / "other", **TINY)  # the seed matters (the test can fail)
    assert not all(torch.equal(x, y) for x, y in zip(_params(a), _params(load_model(other)[0])))


def test_resume_from_checkpoint(run, tmp_path):
    out, _ = run
    path = train(seed=3, out_dir=tmp_path / "resumed", resume_from=out / "checkpoints" / "ppo_128_steps.zip",
                 **{**TINY, "timesteps": 320})
    model, _ = load_model(path.parent)
    assert model.num_timesteps == 320  # 128 from the checkpoint + 3 rollouts of 2 envs x 32 steps
    ev = np.load(tmp_path / "resumed" / "eval" / "evaluations.npz")
    # the source run's evaluation at 128 is carried into the new --out, then the step count continues from 128
    assert list(ev["timesteps"]) == [128, 256]
    np.testing.assert_array_equal(ev["results"][0], np.load(out / "eval" / "evaluations.npz")["results"][0])


def test_cli_train(tmp_path, capsys):
    from chatter_gym.cli import main

    out = tmp_path / "cli"
    argv = ["train", "--preset", "tiny", "--timesteps", "64", "--n-envs", "2", "--seed", "1", "--out", str(out),
            "--no-progress", "--eval-freq", "0", "--hyperparams", "n_steps:32", "batch_size:32",
            "learning_rate:1e-3", "checkpoint_freq:0", "--env-kwargs", "w_power:0.5"]
    rc = main(argv)
    assert rc == 0 and (out / "model.zip").exists()
    cfg = load_config(out)
    assert cfg["learning_rate"] == pytest.approx(1e-3) and cfg["env_kwargs"]["w_power"] == 0.5
    assert cfg["env_kwargs"]["controller"] == "hybrid"  # the file's env kwargs survive the override
    # main()'s own arguments, not the process's (pytest's, or an xdist worker's): was sys.argv[1:]
    assert (out / "command.txt").read_text() == shlex.join(["chatter-gym", *argv]) + "\n"
    assert main(["train", "--preset", "tiny", "--out", str(out), "--hyperparams", "bad"]) == 2
    assert "key:value" in capsys.readouterr().err


def _kernel_source(tmp_path, monkeypatch, caches=()):
    import importlib.util
    from importlib.machinery import ModuleSpec

    src = tmp_path / "driver.py"
    src.write_text("")
    (tmp_path / "__pycache__").mkdir()
    for name in caches:
        (tmp_path / "__pycache__" / name).write_bytes(b"")
    real = importlib.util.find_spec
    fake = ModuleSpec("chatter_gym.sim._kernel.driver", None, origin=str(src))
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: fake if name == fake.name else real(name, *a))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)


@pytest.mark.parametrize("caches, cold", [((), True), (("driver.run_batch-206.py311.nbi",), True),
                                          (("driver.run_batch-206.py311.nbi", "driver.run_batch-206.py311.1.nbc"), False)])
def test_a_cold_simulator_cache_is_announced_before_the_first_step(tmp_path, monkeypatch, capsys, caches, cold):
    from agents import training

    _kernel_source(tmp_path, monkeypatch, caches)
    assert training.simulator_cache_is_cold() is cold
    assert training.note_if_compiling("train") is cold
    err = capsys.readouterr().err
    assert (err == f"[train] {training.COMPILE_NOTE}\n") if cold else err == ""


def test_an_unseen_cache_is_announced_as_possible(tmp_path, monkeypatch, capsys):
    from agents import training

    _kernel_source(tmp_path, monkeypatch)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert training.simulator_cache_is_cold() is None
    training.note_if_compiling("compare")
    assert capsys.readouterr().err == f"[compare] {training.MAYBE_COMPILE_NOTE}\n"


def test_train_time_counts_the_steps_run(run):
    out, _ = run  # 256 steps asked, rollouts of 2 x 32: 256 run
    assert (out / "train_time.txt").read_text().endswith(" s for 256 steps\n")


def test_sim_threads_take_the_pool_and_train_the_same_model(run, tmp_path, monkeypatch):
    """``sim_threads: 2`` runs the kernel's calls on numba's pool while PPO steps the env, and the
    model is the one trained on one thread, bit for bit (the kernel's parts change only which thread
    runs a loop). The pool's use is seen, not assumed: the test fails if no call took it."""
    import numba

    from chatter_gym.sim import threads

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    took = []
    parallel_parts = threads.parallel_parts
    monkeypatch.setattr(threads, "parallel_parts", lambda *a, **k: took.append(parallel_parts(*a, **k)) or took[-1])
    monkeypatch.setattr(threads, "_state", {"threads": None, "pool_pid": None})
    out, _ = run
    pooled = train(seed=3, out_dir=tmp_path / "pooled", **{**TINY, "hyperparams": {**TINY["hyperparams"],
                                                                                    "sim_threads": 2}})
    assert any(p is not None for p in took)
    assert all(torch.equal(x, y) for x, y in zip(_params(load_model(out)[0]), _params(load_model(pooled.parent)[0])))
    assert load_config(pooled.parent)["sim_threads"] == 2
    assert threads.requested_threads() == 1  # the setting ends with the training
    with pytest.raises(ValueError, match="sim_threads must be an integer >= 1"):
        train(seed=3, out_dir=tmp_path / "bad", **{**TINY, "hyperparams": {**TINY["hyperparams"], "sim_threads": 0}})
