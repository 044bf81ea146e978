"""A training run directory that is never mixed: complete files or none, one run's files only.

Rules (the run-safety contract of ``chatter-gym train``):

* every file a run writes goes to a temporary name in the same directory and is renamed into
  place (:func:`atomic_write_text`, :func:`atomic_save_model`): a reader sees the old file or the
  new one, never half of one, even after SIGKILL;
* a new run refuses a non-empty ``--out`` unless ``--resume`` or ``--overwrite`` is given;
  ``--overwrite`` removes the previous run's files first (model first, so a kill in between leaves
  no model under a foreign config);
* a resumed run keeps the saved ``config.yml`` (``--timesteps`` may extend it; any other change is
  refused), continues from the newest complete checkpoint and appends to ``eval/evaluations.npz``;
* a run is *complete* when ``model.zip`` holds at least ``config.yml``'s ``timesteps``
  (:func:`check_run`): ``compare`` refuses anything else.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml

__all__ = ["RunDirError", "check_run", "RUN_FILES", "latest_checkpoint", "saved_timesteps"]

#: Files and folders a training run writes into its directory.
RUN_FILES = ("model.zip", "config.yml", "args.yml", "command.txt", "train_time.txt", "checkpoints", "eval", "tb",
             "compare")
_CHECKPOINT = re.compile(r"^ppo_(\d+)_steps\.zip$")


class RunDirError(ValueError):
    """A run directory that cannot be used as asked (the message says what to do)."""


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def atomic_save_model(model, path: str | Path) -> Path:
    """``model.save(path)`` through a temporary file and a rename (a checkpoint is complete or absent)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_name(path)
    try:
        model.save(str(tmp))  # the .tmp suffix is kept: SB3 appends .zip only to suffix-less names
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def saved_timesteps(path: str | Path) -> int | None:
    """``num_timesteps`` of an SB3 ``.zip`` (read from its ``data`` member), ``None`` if not a complete save."""
    try:
        with zipfile.ZipFile(path) as z:
            if "data" not in z.namelist() or "policy.pth" not in z.namelist():
                return None
            data = json.loads(z.read("data"))
            if z.testzip() is not None:
                return None
    except (OSError, zipfile.BadZipFile, ValueError, KeyError):
        return None
    steps = data.get("num_timesteps") if isinstance(data, dict) else None
    return int(steps) if isinstance(steps, int) else None


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The complete checkpoint with the most steps in ``run_dir/checkpoints`` (``None`` if there is none)."""
    best, best_steps = None, -1
    for p in Path(run_dir, "checkpoints").glob("ppo_*_steps.zip"):
        m = _CHECKPOINT.match(p.name)
        steps = saved_timesteps(p) if m else None
        if steps is not None and steps > best_steps:
            best, best_steps = p, steps
    return best


def _entries(out: Path) -> list[Path]:
    return [p for p in out.iterdir() if not p.name.endswith(".tmp")] if out.is_dir() else []


def prepare_out_dir(out: str | Path, *, resume: bool, overwrite: bool) -> Path:
    """Check that a run may write into ``out`` (nothing is written; see the module rules).

    Raises
    ------
    RunDirError
        If ``out`` is a file or under one, or is non-empty for a new run without ``overwrite``.
    """
    out = Path(out)
    for parent in (out, *out.parents):
        if parent.exists() and not parent.is_dir():
            raise RunDirError(f"--out: {parent} is a file, not a directory")
    if resume and overwrite:
        raise RunDirError("--resume and --overwrite exclude each other")
    if not resume and not overwrite and _entries(out):
        raise RunDirError(f"--out: {out} already holds a run ({', '.join(sorted(p.name for p in _entries(out)))}); "
                          "continue it with --resume, replace it with --overwrite, or choose a new --out")
    return out


def clear_run(out: Path) -> None:
    """Remove a previous run's files from ``out`` (model first) and stale temporary files."""
    for name in RUN_FILES:
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
    remove_stale_temporaries(out)


def remove_stale_temporaries(out: Path) -> None:
    """Remove the temporary files that a killed process left anywhere in the run directory
    (``.NAME.PID.tmp`` of :func:`atomic_write_text` and :func:`atomic_save_model`, in ``checkpoints/``
    too, and the evaluation callback's ``.evaluations.PID.tmp.npz``)."""
    for p in out.rglob(".*.tmp*"):
        if p.is_file():
            p.unlink(missing_ok=True)


def load_run_config(run_dir: str | Path) -> dict:
    """``config.yml`` of a run, as a mapping.

    Raises
    ------
    RunDirError
        If ``run_dir`` is not a directory with a readable mapping in ``config.yml``.
    """
    d = Path(run_dir)
    path = d / "config.yml"
    if not d.is_dir():
        raise RunDirError(f"--model: {d} is not a training run directory (no such directory)")
    if not path.is_file():
        raise RunDirError(f"--model: {d} is not a training run directory (no config.yml)")
    try:
        cfg = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise RunDirError(f"{path}: not valid YAML ({e.__class__.__name__}: {e})") from None
    if not isinstance(cfg, Mapping) or not isinstance(cfg.get("env_id"), str):
        raise RunDirError(f"{path}: expected a mapping with env_id, timesteps, ... (the config a run writes), "
                          f"got {type(cfg).__name__}")
    return dict(cfg)


def check_run(run_dir: str | Path) -> dict:
    """The config of a *complete* run: ``model.zip`` holds at least ``config.yml``'s ``timesteps``.

    Raises
    ------
    RunDirError
        If the run is incomplete (interrupted, or being resumed), or its files do not belong together.
    """
    d = Path(run_dir)
    cfg = load_run_config(d)
    model = d / "model.zip"
    if not model.exists():
        raise RunDirError(f"no saved model at {model}: the run is incomplete; continue it with "
                          f"`chatter-gym train --resume {d} --out {d}`")
    steps = saved_timesteps(model)
    if steps is None:
        raise RunDirError(f"{model} is not a complete SB3 model file")
    want = cfg.get("timesteps")
    if isinstance(want, int) and steps < want:
        raise RunDirError(f"{model} holds {steps} steps but {d / 'config.yml'} asks for {want}: the run is "
                          f"incomplete; continue it with `chatter-gym train --resume {d} --out {d}`")
    return cfg


def eval_history(run_dir: str | Path, up_to: int) -> dict[str, list]:
    """The saved evaluations of a run with timesteps <= ``up_to`` (what a resume continues from)."""
    path = Path(run_dir, "eval", "evaluations.npz")
    out = {"timesteps": [], "results": [], "ep_lengths": []}
    if not path.is_file():
        return out
    try:
        with np.load(path) as ev:
            keep = np.asarray(ev["timesteps"]) <= up_to
            for k in out:
                out[k] = [x.tolist() if hasattr(x, "tolist") else x for x in np.asarray(ev[k])[keep]]
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as e:
        warnings.warn(f"{path}: unreadable ({e.__class__.__name__}: {e}); the evaluation history restarts here",
                      RuntimeWarning, stacklevel=2)
        return {"timesteps": [], "results": [], "ep_lengths": []}
    return out
