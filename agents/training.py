"""PPO training of a gain schedule on ``Chattering-v0`` (stable-baselines3 over the native vector env).

Outputs in ``out_dir``: ``model.zip`` (final policy), ``config.yml`` (the resolved configuration,
enough to rerun), ``args.yml`` (the arguments of :func:`train`), ``command.txt`` (the command
line), ``checkpoints/`` (``CheckpointCallback``; resume with ``resume_from``), ``eval/``
(``EvalCallback`` on the pinned held-out conditions: ``evaluations.npz``, ``best_model.zip``).
"""

from __future__ import annotations

import shlex
import sys
import time
import warnings
from collections.abc import Mapping
from pathlib import Path

import yaml

from chatter_gym.envs.registration import ENV_ID
from chatter_gym.validation import check_int

from .config import PPO_KEYS, deep_merge, load_hyperparams, policy_kwargs_from_config

__all__ = ["train", "resolve_config", "load_model", "load_config", "make_training_env"]


def resolve_config(env_id: str = ENV_ID, *, preset: str | None = None, timesteps: int | None = None,
                   seed: int = 0, n_envs: int | None = None, env_kwargs: Mapping | None = None,
                   hyperparams: Mapping | None = None, eval_freq: int | None = None) -> dict:
    """The full configuration of a run: file blocks, then ``hyperparams``, then explicit arguments."""
    over = dict(hyperparams or {})
    if env_kwargs:
        over = deep_merge(over, {"env_kwargs": dict(env_kwargs)})
    for key, value in (("timesteps", timesteps), ("n_envs", n_envs), ("eval_freq", eval_freq)):
        if value is not None:
            over[key] = value
    cfg = load_hyperparams(env_id, preset, over)
    cfg.update(env_id=env_id, preset=preset, seed=int(seed))
    for key in ("timesteps", "n_envs", "max_episode_steps"):
        check_int(key, cfg.get(key), 1)
    unknown = set(cfg) - set(PPO_KEYS) - {"policy", "policy_kwargs", "timesteps", "n_envs", "max_episode_steps",
                                          "torch_threads", "eval_freq", "checkpoint_freq", "eval_seed",
                                          "env_kwargs", "eval_conditions", "env_id", "preset", "seed"}
    if unknown:
        raise ValueError(f"hyperparams: unknown keys {sorted(unknown)}; PPO keys are {list(PPO_KEYS)}")
    return cfg


def make_training_env(cfg: Mapping):
    """The SB3 ``VecEnv`` of a configuration (native vector env with the SB3 adapter)."""
    if cfg["env_id"] != ENV_ID:
        from stable_baselines3.common.env_util import make_vec_env

        return make_vec_env(cfg["env_id"], n_envs=cfg["n_envs"], seed=cfg["seed"],
                            env_kwargs={**cfg.get("env_kwargs", {}), "max_episode_steps": cfg["max_episode_steps"]})
    from chatter_gym.envs.sb3 import make_sb3_vec_env

    return make_sb3_vec_env(cfg["n_envs"], seed=cfg["seed"], max_episode_steps=cfg["max_episode_steps"],
                            **cfg.get("env_kwargs", {}))


def _callbacks(cfg: Mapping, out: Path, eval_freq: int, progress_bar: bool, n_envs: int):
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    from .callbacks import TqdmCallback, make_pinned_vec_env

    cbs = []
    # SB3 counts callback frequencies in calls (one per vector step), the config in env steps
    if cfg.get("checkpoint_freq"):
        cbs.append(CheckpointCallback(max(1, cfg["checkpoint_freq"] // n_envs), str(out / "checkpoints"),
                                      name_prefix="ppo"))
    conds = cfg.get("eval_conditions") or []
    if eval_freq and conds:
        eval_env = make_pinned_vec_env(conds, cfg["env_id"], cfg.get("eval_seed", 0), cfg["max_episode_steps"],
                                       **cfg.get("env_kwargs", {}))
        cbs.append(EvalCallback(eval_env, n_eval_episodes=len(conds), eval_freq=max(1, eval_freq // n_envs),
                                log_path=str(out / "eval"), best_model_save_path=str(out / "eval"),
                                deterministic=True, verbose=0))
    if progress_bar:
        cbs.append(TqdmCallback(cfg["timesteps"]))
    return cbs


def train(env_id: str = ENV_ID, *, timesteps: int | None = None, seed: int = 0, n_envs: int | None = None,
          preset: str | None = "quick", env_kwargs: Mapping | None = None, hyperparams: Mapping | None = None,
          out_dir: str | Path = "runs/ppo", tensorboard: bool = False, eval_freq: int | None = None,
          progress_bar: bool = False, resume_from: str | Path | None = None, command: str | None = None,
          verbose: int = 0) -> Path:
    """Train PPO on ``env_id`` and save the model, its configuration and the command.

    Parameters
    ----------
    env_id : str
        Gymnasium id; ``"Chattering-v0"`` trains on the native vector env through the SB3 adapter.
    timesteps, n_envs, eval_freq : int or None
        Override the preset's values (environment steps; ``eval_freq=0`` disables evaluation).
    seed : int
        Seeds PPO (torch, action noise) and the training env (sub-env ``i`` gets ``seed + i``).
    preset : str or None
        Block of ``agents/hyperparams/ppo.yml`` (``"tiny"``, ``"quick"``, ``"full"``).
    env_kwargs, hyperparams : mapping or None
        Overrides of the env arguments and of any configuration key (e.g. ``learning_rate``,
        ``policy_kwargs``); already-parsed data.
    out_dir : path
        Output directory (created).
    tensorboard : bool
        Log to ``out_dir/tb`` (needs the ``tensorboard`` package).
    progress_bar : bool
        tqdm bar over environment steps.
    resume_from : path or None
        A checkpoint ``.zip``: training continues from its step count up to ``timesteps``.
    command : str or None
        Text written to ``command.txt`` (default: this process's command line).

    Returns
    -------
    pathlib.Path
        ``out_dir / "model.zip"``.
    """
    import torch
    from stable_baselines3 import PPO

    args = dict(env_id=env_id, timesteps=timesteps, seed=seed, n_envs=n_envs, preset=preset,
                env_kwargs=dict(env_kwargs or {}), hyperparams=dict(hyperparams or {}), out_dir=str(out_dir),
                tensorboard=tensorboard, eval_freq=eval_freq, progress_bar=progress_bar,
                resume_from=None if resume_from is None else str(resume_from))
    cfg = resolve_config(env_id, preset=preset, timesteps=timesteps, seed=seed, n_envs=n_envs,
                         env_kwargs=env_kwargs, hyperparams=hyperparams, eval_freq=eval_freq)
    if tensorboard:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise ValueError("tensorboard=True needs the tensorboard package (pip install tensorboard)") from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    (out / "args.yml").write_text(yaml.safe_dump(args, sort_keys=False))
    (out / "command.txt").write_text((command or shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])) + "\n")

    torch.set_num_threads(int(cfg.get("torch_threads", 1)))
    env = make_training_env(cfg)
    tb = str(out / "tb") if tensorboard else None
    if resume_from is not None:
        model = PPO.load(str(resume_from), env=env, device="cpu", tensorboard_log=tb)
        model.set_random_seed(cfg["seed"] + model.num_timesteps)  # a fresh but reproducible stream
    else:
        ppo_kw = {k: cfg[k] for k in PPO_KEYS if k in cfg}
        model = PPO(cfg.get("policy", "MlpPolicy"), env, seed=cfg["seed"], device="cpu", verbose=verbose,
                    tensorboard_log=tb, policy_kwargs=policy_kwargs_from_config(cfg.get("policy_kwargs")), **ppo_kw)
    remaining = cfg["timesteps"] - model.num_timesteps
    t0 = time.perf_counter()
    if remaining > 0:
        # the eval env is a DummyVecEnv of pinned single envs, the training env the native vector
        # env: different types on purpose, so SB3's "not of the same type" warning is noise here
        warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
        model.learn(remaining, callback=_callbacks(cfg, out, cfg.get("eval_freq", 0), progress_bar, cfg["n_envs"]),
                    reset_num_timesteps=resume_from is None, tb_log_name="ppo")
    path = out / "model.zip"
    model.save(str(path))
    (out / "train_time.txt").write_text(f"{time.perf_counter() - t0:.1f} s for {max(remaining, 0)} steps\n")
    env.close()
    return path


def load_config(model_dir: str | Path) -> dict:
    """The ``config.yml`` of a training run (``model_dir`` or a file inside it)."""
    d = Path(model_dir)
    d = d.parent if d.is_file() else d
    return yaml.safe_load((d / "config.yml").read_text())


def load_model(model_dir: str | Path, which: str = "model.zip"):
    """``(PPO model, config)`` of a training run directory (CPU)."""
    from stable_baselines3 import PPO

    d = Path(model_dir)
    path = d if d.is_file() else d / which
    run = path.parent.parent if path.parent.name in ("eval", "checkpoints") else path.parent
    return PPO.load(str(path), device="cpu"), load_config(run)
