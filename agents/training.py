"""PPO training of a gain schedule on ``Chattering-v0`` (stable-baselines3 over the native vector env).

Outputs in ``out_dir``: ``model.zip`` (final policy), ``config.yml`` (the resolved configuration,
enough to rerun), ``args.yml`` (the arguments of :func:`train`), ``command.txt`` (the command
line), ``checkpoints/`` (complete or absent; resume with ``resume_from``), ``eval/``
(``EvalCallback`` on the pinned held-out conditions: ``evaluations.npz``, ``best_model.zip``).
Every file is written atomically; the directory rules are in :mod:`agents.rundir`.
"""

from __future__ import annotations

import shlex
import sys
import time
import warnings
from collections.abc import Mapping
from pathlib import Path

import gymnasium as gym
import yaml

from chatter_gym.envs.registration import ENV_ID
from chatter_gym.validation import check_int

from .config import PPO_KEYS, deep_merge, load_hyperparams, policy_kwargs_from_config, ppo_kwargs_from_config, validate_config
from .rundir import (
    RUN_DIRS,
    RunDirError,
    atomic_save_model,
    atomic_write_text,
    checkpoint_problem,
    clear_run,
    eval_history,
    latest_checkpoint,
    load_run_config,
    prepare_out_dir,
    remove_stale_temporaries,
    write_manifest,
)

__all__ = ["train", "resolve_config", "load_model", "load_config", "make_training_env", "env_kwargs_of"]

#: Printed to stderr before the first env step when the simulator is not compiled yet (numba).
COMPILE_NOTE = ("compiling the simulator (numba), once for this installation: about 2-3 min on 2 idle cores, "
                "longer under load; later runs start in seconds")
#: The same when the cache cannot be seen (``NUMBA_CACHE_DIR`` set, or an install numba cannot write to).
MAYBE_COMPILE_NOTE = ("the first env step compiles the simulator (numba) unless a compiled copy is cached "
                      "(a few minutes, once; then seconds)")


def simulator_cache_is_cold() -> bool | None:
    """Whether the simulator's entry points have no numba cache beside their source yet (the first
    env step then compiles them for minutes); None where that cannot be told cheaply (a
    ``NUMBA_CACHE_DIR``, or a source directory numba cannot write its cache to).

    One directory listing: :mod:`chatter_gym.numba_cache` has already removed, when ``chatter_gym``
    was imported, every cached overload older than a source it depends on.
    """
    import importlib.util
    import os

    spec = importlib.util.find_spec("chatter_gym.sim._kernel.driver")
    if spec is None or not spec.origin or os.environ.get("NUMBA_CACHE_DIR"):
        return None
    source = Path(spec.origin)
    cache = source.parent / "__pycache__"
    if not os.access(cache if cache.is_dir() else source.parent, os.W_OK):
        return None
    return not any(cache.glob(f"{source.stem}.run_batch*.nbc"))


def note_if_compiling(stage: str) -> bool | None:
    """Print ``[stage]`` and :data:`COMPILE_NOTE` to stderr if the simulator's cache is cold (or
    :data:`MAYBE_COMPILE_NOTE` where that cannot be seen): to be called before the first env step,
    which would otherwise be minutes of silence. Returns :func:`simulator_cache_is_cold`."""
    cold = simulator_cache_is_cold()
    if cold is not False:
        print(f"[{stage}] {COMPILE_NOTE if cold else MAYBE_COMPILE_NOTE}", file=sys.stderr, flush=True)
    return cold


def resolve_config(env_id: str = ENV_ID, *, preset: str | None = None, timesteps: int | None = None,
                   seed: int = 0, n_envs: int | None = None, env_kwargs: Mapping | None = None,
                   hyperparams: Mapping | None = None, eval_freq: int | None = None) -> dict:
    """The full configuration of a run: file blocks, then ``hyperparams``, then explicit arguments."""
    over = _overrides(timesteps=timesteps, n_envs=n_envs, env_kwargs=env_kwargs, hyperparams=hyperparams,
                      eval_freq=eval_freq)
    cfg = load_hyperparams(env_id, preset, over)
    cfg.update(env_id=env_id, preset=preset, seed=int(seed))
    return _checked(cfg)


def _overrides(*, timesteps, n_envs, env_kwargs, hyperparams, eval_freq) -> dict:
    over = dict(hyperparams or {})
    if env_kwargs:
        over = deep_merge(over, {"env_kwargs": dict(env_kwargs)})
    for key, value in (("timesteps", timesteps), ("n_envs", n_envs), ("eval_freq", eval_freq)):
        if value is not None:
            over[key] = value
    return over


def _checked(cfg: dict) -> dict:
    for key in ("timesteps", "n_envs", "max_episode_steps"):
        check_int(key, cfg.get(key), 1)
    unknown = set(cfg) - set(PPO_KEYS) - {"policy", "policy_kwargs", "timesteps", "n_envs", "max_episode_steps",
                                          "torch_threads", "sim_threads", "eval_freq", "checkpoint_freq", "eval_seed",
                                          "env_kwargs", "eval_conditions", "env_id", "preset", "seed",
                                          "compare_episode_steps"}
    if unknown:
        raise ValueError(f"hyperparams: unknown keys {sorted(unknown)}; PPO keys are {list(PPO_KEYS)}")
    if not isinstance(cfg.get("env_kwargs") or {}, Mapping):
        raise ValueError(f"env_kwargs must be a mapping, got {cfg['env_kwargs']!r}")
    validate_config(cfg)
    return cfg


def env_kwargs_of(cfg: Mapping) -> dict:
    """The env arguments of a run: those its env id is registered with, then ``env_kwargs``."""
    from chatter_gym.envs.registration import env_kwargs_of as registered, is_chattering_id

    if is_chattering_id(cfg["env_id"]):
        return registered(cfg["env_id"], cfg.get("env_kwargs"))
    return dict(cfg.get("env_kwargs") or {})


def make_training_env(cfg: Mapping):
    """The SB3 ``VecEnv`` of a configuration (native vector env with the SB3 adapter for every chatter_gym id).

    Raises
    ------
    ValueError
        If the env id is unknown or an env argument is not one of the env's (named).
    """
    from chatter_gym.envs.registration import is_chattering_id

    env_id, env_kwargs = cfg["env_id"], dict(cfg.get("env_kwargs") or {})
    try:
        if is_chattering_id(env_id):
            from chatter_gym.envs.sb3 import make_sb3_vec_env

            return make_sb3_vec_env(cfg["n_envs"], seed=cfg["seed"], max_episode_steps=cfg["max_episode_steps"],
                                    env_id=env_id, **env_kwargs)
        from stable_baselines3.common.env_util import make_vec_env

        return make_vec_env(env_id, n_envs=cfg["n_envs"], seed=cfg["seed"],
                            env_kwargs={**env_kwargs, "max_episode_steps": cfg["max_episode_steps"]})
    except TypeError as e:  # an argument the env does not take
        raise ValueError(f"--env-kwargs: {e}") from None
    except gym.error.Error as e:  # NameNotFound, ...
        raise ValueError(f"--env: {e}") from None


def _callbacks(cfg: Mapping, out: Path, progress_bar: bool, history: Mapping | None):
    from .callbacks import AtomicCheckpointCallback, PhysicsLogger, RunEvalCallback, TqdmCallback, make_pinned_vec_env

    n_envs, eval_freq = cfg["n_envs"], cfg.get("eval_freq", 0)
    cbs = [PhysicsLogger()]
    # SB3 counts callback frequencies in calls (one per vector step), the config in env steps.
    # Evaluation before checkpoint: a checkpoint at step s implies the evaluation at s is saved,
    # so a resume from it has the whole history up to s.
    conds = cfg.get("eval_conditions") or []
    if eval_freq and conds:
        eval_env = make_pinned_vec_env(conds, cfg["env_id"], cfg.get("eval_seed", 0), cfg["max_episode_steps"],
                                       **cfg.get("env_kwargs", {}))
        cbs.append(RunEvalCallback(eval_env, run_eval_dir=out / "eval", history=history,
                                   n_eval_episodes=len(conds), eval_freq=max(1, eval_freq // n_envs),
                                   deterministic=True, verbose=0))
    if cfg.get("checkpoint_freq"):
        cbs.append(AtomicCheckpointCallback(max(1, cfg["checkpoint_freq"] // n_envs), str(out / "checkpoints"),
                                            name_prefix="ppo"))
    if progress_bar:
        cbs.append(TqdmCallback(cfg["timesteps"]))
    return cbs


def _resume_source(resume_from) -> tuple[Path | None, Path | None]:
    """``(checkpoint or None, run directory or None)`` of ``--resume`` (a checkpoint ``.zip`` or a run directory)."""
    src = Path(resume_from)
    if src.is_dir():
        return latest_checkpoint(src), src
    if not src.is_file():
        raise RunDirError(f"--resume: no checkpoint at {src} (give a checkpoint .zip or a run directory)")
    problem = checkpoint_problem(src)
    if problem is not None:
        raise RunDirError(f"--resume: {src} is not a complete SB3 checkpoint: {problem}")
    run = src.parent.parent if src.parent.name == "checkpoints" else None
    return src, run


def _resumed_config(saved: Mapping, new: Mapping) -> dict:
    """The saved config of a resumed run; ``timesteps`` may grow, any other change is refused."""
    changed = sorted(k for k in set(saved) | set(new) if k not in ("timesteps", "preset", "seed")
                     and saved.get(k) != new.get(k))
    if changed:
        raise RunDirError(f"--resume: these settings differ from the run's config.yml: {changed}; resume with "
                          "the run's own settings (only --timesteps may change), or train into a new --out")
    return {**dict(saved), "timesteps": new["timesteps"]}


def _build_model(cfg: Mapping, env, checkpoint: Path | None, tb: str | None, verbose: int):
    from stable_baselines3 import PPO

    if checkpoint is not None:
        model = PPO.load(str(checkpoint), env=env, device="cpu", tensorboard_log=tb, verbose=verbose)
        model.set_random_seed(cfg["seed"] + model.num_timesteps)  # a fresh but reproducible stream
        return model
    from .asymmetric import policy_from_config

    ppo_kw = ppo_kwargs_from_config(cfg)
    return PPO(policy_from_config(cfg.get("policy", "MlpPolicy")), env, seed=cfg["seed"], device="cpu", verbose=verbose,
               tensorboard_log=tb, policy_kwargs=policy_kwargs_from_config(cfg.get("policy_kwargs")), **ppo_kw)


def _run_config(out: Path | None, src_run: Path | None, *, env_id, preset, timesteps, seed, n_envs, env_kwargs,
                hyperparams, eval_freq) -> dict:
    """The config of a run: resolved from the arguments, or, when resuming a run with a saved
    ``config.yml`` (in ``out`` or the checkpoint's run), that config, which explicit overrides
    may not change (env id, preset and seed are the saved ones)."""
    saved_dir = next((d for d in (out, src_run) if d is not None and (d / "config.yml").is_file()), None)
    if saved_dir is None:
        return resolve_config(env_id, preset=preset, timesteps=timesteps, seed=seed, n_envs=n_envs,
                              env_kwargs=env_kwargs, hyperparams=hyperparams, eval_freq=eval_freq)
    saved = load_run_config(saved_dir)
    over = _overrides(timesteps=timesteps, n_envs=n_envs, env_kwargs=env_kwargs, hyperparams=hyperparams,
                      eval_freq=eval_freq)
    return _checked(_resumed_config(saved, deep_merge(saved, over)))


def _history(out: Path, src_run: Path | None, checkpoint: Path | None, steps: int) -> dict:
    """The evaluations a resumed run continues: those of ``out`` (resumed in place), else those of
    the checkpoint's run up to the checkpoint's step (a checkpoint resumed into a new ``--out``)."""
    if (out / "eval" / "evaluations.npz").is_file() or (src_run is not None and src_run.resolve() == out.resolve()):
        return eval_history(out, steps)
    if src_run is not None:
        return eval_history(src_run, steps)
    if checkpoint is not None:
        print(f"[train] {checkpoint} is not in a run's checkpoints/ folder: the evaluations before it are not "
              f"known, so this run's evaluation history starts after step {steps}", file=sys.stderr, flush=True)
    return eval_history(out, steps)


def _write_run_files(out: Path, cfg: Mapping, args: Mapping, command: str | None, overwrite: bool) -> None:
    """The run's own files, each written atomically (after a previous run's own files are cleared),
    the manifest first: from then on the directory is marked as a run."""
    kept = clear_run(out) if overwrite else []
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # left by a killed process: only the run's own .NAME.PID.tmp
    write_manifest(out, created_dirs=[*kept, *(d for d in RUN_DIRS if not (out / d).exists())])
    atomic_write_text(out / "config.yml", yaml.safe_dump(dict(cfg), sort_keys=False))
    atomic_write_text(out / "args.yml", yaml.safe_dump(dict(args), sort_keys=False))
    atomic_write_text(out / "command.txt", (command or shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])) + "\n")


def train(env_id: str = ENV_ID, *, timesteps: int | None = None, seed: int = 0, n_envs: int | None = None,
          preset: str | None = "quick", env_kwargs: Mapping | None = None, hyperparams: Mapping | None = None,
          out_dir: str | Path = "runs/ppo", tensorboard: bool = False, eval_freq: int | None = None,
          progress_bar: bool = False, resume_from: str | Path | None = None, overwrite: bool = False,
          command: str | None = None, verbose: int = 0) -> Path:
    """Train PPO on ``env_id`` and save the model, its configuration and the command.

    Every argument is checked, the env and the model are built, and only then is anything written;
    every file is written atomically (the run-directory rules are in :mod:`agents.rundir`).

    Parameters
    ----------
    env_id : str
        Gymnasium id; every chatter_gym id (``Chattering-v0``, ``ChatteringHybrid-v0``, ...) trains
        on the native vector env through the SB3 adapter.
    timesteps, n_envs, eval_freq : int or None
        Override the preset's values (environment steps; ``eval_freq=0`` disables evaluation).
        PPO collects whole rollouts of ``n_steps * n_envs`` steps, so it stops at ``timesteps``
        rounded up to a multiple of that (:func:`agents.callbacks.final_timesteps`).
    seed : int
        Seeds PPO (torch, action noise) and the training env (sub-env ``i`` gets ``seed + i``).
    preset : str or None
        A block of ``agents/hyperparams/ppo.yml`` (``"tiny"``, ``"quick"``, ``"full"``, and the
        study's recipes: every block the file names).
    env_kwargs, hyperparams : mapping or None
        Overrides of the env arguments and of any configuration key; already-parsed data.
    out_dir : path
        Output directory: must be empty or absent unless ``resume_from`` or ``overwrite``.
    tensorboard, progress_bar : bool
        Log to ``out_dir/tb`` (SB3's scalars and ``physics/*``); a tqdm bar over environment steps.
        Either way, a line on stderr says so before the first env step when the simulator is
        compiled then (:func:`simulator_cache_is_cold`).
    resume_from : path or None
        A checkpoint ``.zip`` or a run directory (its newest checkpoint that loads; a broken one is
        skipped with a warning naming it). The run's saved ``config.yml`` is kept (its env id,
        preset and seed); ``timesteps`` may extend it, any other change raises. Evaluations are
        appended to ``eval/evaluations.npz``; a checkpoint resumed into a new ``out_dir`` brings
        its run's evaluations up to the checkpoint's step. ``out_dir`` must be that run's
        directory, or empty or absent.
    overwrite : bool
        Replace the run in ``out_dir``: its own files are removed first (:func:`agents.rundir.clear_run`;
        anything else in the directory stays). A non-empty ``out_dir`` that holds no run is refused.
    command : str or None
        Text written to ``command.txt`` (default: this process's command line).

    Returns
    -------
    pathlib.Path
        ``out_dir / "model.zip"``; a ``ValueError`` (nothing written) for any invalid argument.
    """
    import torch

    from chatter_gym.sim.threads import use_threads

    args = dict(env_id=env_id, timesteps=timesteps, seed=seed, n_envs=n_envs, preset=preset,
                env_kwargs=dict(env_kwargs or {}), hyperparams=dict(hyperparams or {}), out_dir=str(out_dir),
                tensorboard=tensorboard, eval_freq=eval_freq, progress_bar=progress_bar,
                resume_from=None if resume_from is None else str(resume_from), overwrite=overwrite)
    out = prepare_out_dir(out_dir, resume=resume_from is not None, overwrite=overwrite)
    checkpoint, src_run = _resume_source(resume_from) if resume_from is not None else (None, None)
    cfg = _run_config(out if resume_from is not None else None, src_run, env_id=env_id, preset=preset,
                      timesteps=timesteps, seed=seed, n_envs=n_envs, env_kwargs=env_kwargs, hyperparams=hyperparams,
                      eval_freq=eval_freq)
    if tensorboard:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise ValueError("tensorboard=True needs the tensorboard package (pip install tensorboard)") from None
    torch.set_num_threads(int(cfg.get("torch_threads", 1)))
    note_if_compiling("train")
    env = make_training_env(cfg)
    tb = str(out / "tb") if tensorboard else None
    try:
        model = _build_model(cfg, env, checkpoint, tb, verbose)
    except (AssertionError, ValueError) as e:  # SB3's own checks (spaces of a checkpoint, sizes, ...)
        env.close()
        raise ValueError(f"cannot build the PPO model: {e}") from None
    history = _history(out, src_run, checkpoint, model.num_timesteps) if resume_from is not None else None

    _write_run_files(out, cfg, args, command, overwrite)  # everything is valid: from here on the run writes
    start = model.num_timesteps
    remaining = cfg["timesteps"] - start
    t0 = time.perf_counter()
    if remaining > 0:
        # the eval env is a DummyVecEnv of pinned single envs, the training env the native vector
        # env: different types on purpose, so SB3's "not of the same type" warning is noise here
        warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
        # sim_threads > 1: the kernel's calls take numba's pool while torch waits for the env (PPO
        # steps the env and the policy in turn); the same bits either way (chatter_gym.sim.threads)
        with use_threads(int(cfg.get("sim_threads", 1))):
            model.learn(remaining, callback=_callbacks(cfg, out, progress_bar, history),
                        reset_num_timesteps=checkpoint is None, tb_log_name="ppo")
    path = atomic_save_model(model, out / "model.zip")
    # PPO runs whole rollouts (n_steps x n_envs steps), so it may run past the configured total
    atomic_write_text(out / "train_time.txt", f"{time.perf_counter() - t0:.1f} s for {model.num_timesteps - start} steps\n")
    write_manifest(out)  # now with the checkpoints, evaluations and tensorboard logs written
    env.close()
    return path


def load_config(model_dir: str | Path) -> dict:
    """The ``config.yml`` of a training run (``model_dir`` or a file inside it)."""
    d = Path(model_dir)
    return load_run_config(d.parent if d.is_file() else d)


def load_model(model_dir: str | Path, which: str = "model.zip"):
    """``(PPO model, config)`` of a training run directory (CPU)."""
    from stable_baselines3 import PPO

    d = Path(model_dir)
    path = d if d.is_file() else d / which
    run = path.parent.parent if path.parent.name in ("eval", "checkpoints") else path.parent
    return PPO.load(str(path), device="cpu"), load_config(run)
