"""The RL Baselines3 Zoo as a client (third-party-clients.md): train from the registered id with the
project's Zoo-format hyperparameter file, evaluate during training (the Zoo's eval env is built from
the id alone), then ``enjoy`` the result. Tiny budget: -n 2000."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rl_zoo3")

ROOT = Path(__file__).resolve().parents[2]
ZOO_FILE = ROOT / "agents" / "hyperparams" / "zoo_ppo.yml"


def _run(args, cwd):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


def test_zoo_file_has_the_hyperparameters_of_the_project_config():
    from agents.config import PPO_KEYS
    from agents.training import resolve_config

    zoo = yaml.safe_load(ZOO_FILE.read_text())
    for env_id in ("ChatteringHybrid-v0", "Chattering-v0"):
        cfg, z = resolve_config(env_id), zoo[env_id]
        assert "env_kwargs" not in z  # the id carries its arguments
        assert {k: z[k] for k in PPO_KEYS if k in z} == {k: cfg[k] for k in PPO_KEYS if k in z}
        assert z["n_envs"] == cfg["n_envs"] and z["policy"] == cfg["policy"]
        pk = cfg["policy_kwargs"]
        assert z["policy_kwargs"] == {"net_arch": pk["net_arch"], "log_std_init": pk["log_std_init"]}
        assert pk["activation_fn"] == "tanh"  # PPO's default activation, so the Zoo file need not name it


@pytest.mark.slow  # required evidence: stays in the default run
def test_zoo_train_and_enjoy_end_to_end(tmp_path):
    train = _run(["rl_zoo3.train", "--algo", "ppo", "--env", "ChatteringHybrid-v0", "--gym-packages", "chatter_gym",
                  "-n", "2000", "--conf-file", str(ZOO_FILE), "-f", "logs", "--seed", "0", "--num-threads", "1",
                  "--eval-freq", "1024", "--eval-episodes", "2", "--n-eval-envs", "1"], tmp_path)
    assert train.returncode == 0, train.stderr[-3000:]
    assert "Eval num_timesteps=1024" in train.stdout and "Eval num_timesteps=2048" in train.stdout
    run = tmp_path / "logs" / "ppo" / "ChatteringHybrid-v0_1"
    assert (run / "ChatteringHybrid-v0.zip").exists() and (run / "evaluations.npz").exists()
    enjoy = _run(["rl_zoo3.enjoy", "--algo", "ppo", "--env", "ChatteringHybrid-v0", "--gym-packages", "chatter_gym",
                  "-f", "logs", "--exp-id", "1", "--no-render", "-n", "40"], tmp_path)
    assert enjoy.returncode == 0, enjoy.stderr[-3000:]
    assert "2 Episodes" in enjoy.stdout and "Mean episode length: 20.00" in enjoy.stdout
