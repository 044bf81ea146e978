"""A training run directory that is never mixed: complete files or none, one run's files only.

Rules (the run-safety contract of ``chatter-gym train``):

* every file a run writes goes to a temporary name in the same directory and is renamed into
  place (:func:`atomic_write_text`, :func:`atomic_save_model`): a reader sees the old file or the
  new one, never half of one, even after SIGKILL;
* a run *owns* only the files it writes, under the names it writes them (:func:`run_files`:
  ``model.zip``, ``config.yml``, ``checkpoints/ppo_N_steps.zip``, ``eval/evaluations.npz``, ...,
  ``compare``'s report files) and its own temporaries ``.NAME.PID.tmp`` of those names
  (:func:`run_temporaries`); the manifest ``run.json`` lists them and the folders the run created,
  and marks the directory as a run. Nothing else in the directory is ever removed or changed;
* a new run refuses a non-empty ``--out`` unless ``--resume`` or ``--overwrite`` is given, and both
  refuse a non-empty ``--out`` that holds no run (no ``config.yml`` or ``run.json``);
  ``--overwrite`` removes the previous run's own files first (model first, so a kill in between
  leaves no model under a foreign config; the manifest last) and the folders the run created,
  only if they are empty then;
* a resumed run keeps the saved ``config.yml`` (``--timesteps`` may extend it; any other change is
  refused), continues from the newest checkpoint that loads (a torn one, or one whose zip is valid
  but whose tensors do not load, is skipped with a warning naming it) and appends to
  ``eval/evaluations.npz`` (a checkpoint resumed into a new ``--out`` brings its run's evaluations
  up to the checkpoint's step);
* a run is *complete* when ``model.zip`` holds at least ``config.yml``'s ``timesteps``
  (:func:`check_run`): ``compare`` refuses anything else.
"""

from __future__ import annotations

import io
import json
import os
import re
import warnings
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import yaml

from chatter_gym.records import Field, Schema, read_json_record, read_record, warn_bad_entry

__all__ = ["RunDirError", "check_run", "RUN_FILES", "MANIFEST", "latest_checkpoint", "saved_timesteps",
           "checkpoint_problem", "holds_run", "run_files", "run_temporaries", "read_manifest", "write_manifest"]

#: Files and folders a training run writes into its directory (the folders hold only the files
#: :data:`OUTPUT_GLOBS` names; ``compare/`` is written by ``chatter-gym compare``).
RUN_FILES = ("model.zip", "config.yml", "args.yml", "command.txt", "train_time.txt", "run.json", "checkpoints",
             "eval", "tb", "compare")
#: The run's manifest: the files it owns and the folders it created (JSON).
MANIFEST = "run.json"
#: Folders a run (or ``compare`` into it) creates; removed by ``--overwrite`` only when empty.
RUN_DIRS = ("checkpoints", "eval", "tb", "compare")
#: Every file a run, or ``compare`` into it, writes, relative to the run directory; the manifest
#: last (it is removed last, so a kill while clearing leaves the directory marked as a run).
OUTPUT_GLOBS = ("model.zip", "config.yml", "args.yml", "command.txt", "train_time.txt", "checkpoints/ppo_*_steps.zip",
                "eval/evaluations.npz", "eval/best_model.zip", "tb/ppo_*/events.out.tfevents.*",
                "compare/compare.json", "compare/compare.md", "compare/gains.png", "compare/schedule.png", MANIFEST)
_OUTPUT = re.compile(r"model\.zip|config\.yml|args\.yml|command\.txt|train_time\.txt|run\.json"
                     r"|checkpoints/ppo_\d+_steps\.zip|eval/(?:evaluations\.npz|best_model\.zip)"
                     r"|tb/ppo_\d+/events\.out\.tfevents\.[^/]+"
                     r"|compare/(?:compare\.json|compare\.md|gains\.png|schedule\.png)")
# _tmp_name's ``.NAME.PID.tmp`` (in the folders atomic writes go to), and the evaluation callback's
# ``.evaluations.PID.tmp.npz`` (np.savez keeps a name ending in .npz)
_TEMPORARY = re.compile(r"(?P<dir>(?:checkpoints/|eval/)?)\.(?P<name>[^/]+)\.\d+\.tmp")
_EVAL_TEMPORARY = re.compile(r"eval/\.evaluations\.\d+\.tmp\.npz")
_CHECKPOINT = re.compile(r"^ppo_(\d+)_steps\.zip$")
_MANIFEST_SCHEMA = Schema("run directory", {"chatter_gym_run": Field(int), "files": Field(list, items=Field(str)),
                                            "dirs": Field(list, items=Field(str))},
                          remedy="reading the directory by its file names; the next run rewrites it")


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


def checkpoint_problem(path: str | Path) -> str | None:
    """Why the SB3 save at ``path`` cannot be resumed from, or ``None`` if it can.

    A complete zip is not enough: every ``.pth`` member is loaded as SB3 loads it (``torch.load``
    with ``weights_only=True``), so a CRC-valid zip holding garbage tensors is caught here, by
    name, rather than as torch's traceback in the middle of ``PPO.load``.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp(), "ppo_1_steps.zip")
    >>> _ = p.write_bytes(b"PK torn")
    >>> checkpoint_problem(p)
    'not a complete SB3 save (torn, or not a zip with data and policy.pth)'
    """
    if saved_timesteps(path) is None:
        return "not a complete SB3 save (torn, or not a zip with data and policy.pth)"
    import torch

    member = None
    try:
        with zipfile.ZipFile(path) as z, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch's notes on a pickle protocol: the outcome is what counts
            for member in (n for n in z.namelist() if n.endswith(".pth")):
                torch.load(io.BytesIO(z.read(member)), map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - garbage bytes fail torch's unpickler in many ways (struct.error, ...)
        return f"its {member} does not load ({_torch_reason(e)})"
    return None


def _torch_reason(e: BaseException) -> str:
    """The gist of a torch.load error (its weights-only message buries it under advice about trust)."""
    lines = [line.strip() for line in str(e).splitlines() if line.strip()]
    if "WeightsUnpickler error:" in str(e):
        after = str(e).split("WeightsUnpickler error:", 1)[1].strip().splitlines()
        lines = [line.strip() for line in after if line.strip()] or lines
    cls = e.__class__.__name__
    cls = f"{e.__class__.__module__}.{cls}" if cls.islower() else cls  # struct.error, not just "error"
    return f"{cls}: {lines[0][:160]}" if lines else cls


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The checkpoint with the most steps in ``run_dir/checkpoints`` that loads (``None`` if there is none).

    A checkpoint that is torn or whose tensors do not load (:func:`checkpoint_problem`) is skipped
    with a ``RuntimeWarning`` naming it, and the next older one is tried.
    """
    found = []
    for p in Path(run_dir, "checkpoints").glob("ppo_*_steps.zip"):
        m = _CHECKPOINT.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
    for _, p in sorted(found, reverse=True):
        problem = checkpoint_problem(p)
        if problem is None:
            return p
        warn_bad_entry("checkpoint", p, problem, remedy="skipping it, trying an older checkpoint")
    return None


def _below(out: Path, p: Path) -> bool:
    """Whether ``p`` lies in ``out`` through real folders (a symlinked folder is the user's, never entered)."""
    return all(not q.is_symlink() for q in p.parents if q != out and out in q.parents)


def run_files(out: str | Path) -> list[Path]:
    """The files in ``out`` that a run (or ``compare`` into it) wrote, by their names: the only
    files ``--overwrite`` removes (``model.zip`` first, the manifest last).

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("model.zip", "checkpoints/ppo_8_steps.zip", "checkpoints/mine.zip", "notes.txt"):
    ...     (d / name).parent.mkdir(exist_ok=True)
    ...     _ = (d / name).write_text("x")
    >>> [p.relative_to(d).as_posix() for p in run_files(d)]
    ['model.zip', 'checkpoints/ppo_8_steps.zip']
    """
    out = Path(out)
    found = []
    for pattern in OUTPUT_GLOBS:
        for p in sorted(out.glob(pattern)):
            rel = p.relative_to(out).as_posix()
            if _OUTPUT.fullmatch(rel) and p.is_file() and _below(out, p) and p not in found:
                found.append(p)
    return found


def is_run_temporary(rel: str) -> bool:
    """Whether ``rel`` (a path relative to a run directory) is a temporary of a file the run writes."""
    m = _TEMPORARY.fullmatch(rel)
    return bool(_EVAL_TEMPORARY.fullmatch(rel) or (m and _OUTPUT.fullmatch(m["dir"] + m["name"])))


def run_temporaries(out: str | Path) -> Iterator[Path]:
    """The temporary files a killed run left in ``out``, ``out/checkpoints`` and ``out/eval``: only
    ``.NAME.PID.tmp`` of a file the run writes (``.model.zip.123.tmp``, ``checkpoints/.ppo_256_steps.zip.123.tmp``)
    and ``eval/.evaluations.PID.tmp.npz``; a user's ``.draft.tmp`` or ``.data.tmp.csv`` is not one."""
    out = Path(out)
    for sub in (out, out / "checkpoints", out / "eval"):
        if sub.is_dir() and (sub == out or not sub.is_symlink()):
            for p in sorted(sub.glob(".*.tmp*")):
                if p.is_file() and is_run_temporary(p.relative_to(out).as_posix()):
                    yield p


def read_manifest(out: str | Path) -> dict | None:
    """``run.json`` of ``out`` as ``{"files": [...], "dirs": [...]}``, ``None`` if there is none.

    Only entries a run can own are kept (a name in :data:`RUN_DIRS`, a file named by
    :data:`OUTPUT_GLOBS`), so a manifest edited by hand cannot make ``--overwrite`` remove anything
    else. An unreadable or malformed manifest gets one warning naming it (:mod:`chatter_gym.records`)
    and is read as absent (the run rewrites it).
    """
    data = read_json_record(Path(out, MANIFEST), _MANIFEST_SCHEMA)
    if data is None:
        return None
    return {"files": [f for f in data["files"] if _OUTPUT.fullmatch(f)], "dirs": [d for d in data["dirs"] if d in RUN_DIRS]}


def write_manifest(out: str | Path, created_dirs=()) -> Path:
    """(Re)write ``run.json``: the run's files now in ``out`` (:func:`run_files`) and the folders it
    created (``created_dirs`` joined to those the manifest already names)."""
    out = Path(out)
    old = read_manifest(out) or {"dirs": []}
    files = sorted({p.relative_to(out).as_posix() for p in run_files(out)} | {MANIFEST})
    dirs = sorted(set(old["dirs"]) | {d for d in created_dirs if d in RUN_DIRS})
    return atomic_write_text(out / MANIFEST, json.dumps({"chatter_gym_run": 1, "files": files, "dirs": dirs},
                                                        indent=1) + "\n")


def holds_run(out: str | Path) -> bool:
    """Whether ``out`` holds a training run (a ``config.yml`` or a manifest)."""
    return Path(out, "config.yml").is_file() or Path(out, MANIFEST).is_file()


def _entries(out: Path) -> list[Path]:
    """What ``out`` holds apart from a killed run's temporaries."""
    if not out.is_dir():
        return []
    return [p for p in out.iterdir() if not (p.is_file() and is_run_temporary(p.name))]


def _names(entries: list[Path], at_most: int = 6) -> str:
    names = sorted(p.name for p in entries)
    return ", ".join(names[:at_most]) + (f", ... ({len(names)} entries)" if len(names) > at_most else "")


def prepare_out_dir(out: str | Path, *, resume: bool, overwrite: bool) -> Path:
    """Check that a run may write into ``out`` (nothing is written; see the module rules).

    Raises
    ------
    RunDirError
        If ``out`` is a file or under one; if it is non-empty for a new run without ``overwrite``;
        or if it is non-empty and holds no run (no ``config.yml`` or ``run.json``) for
        ``overwrite`` or ``resume``, which only ever write into a run's directory or an empty one.
    """
    out = Path(out)
    for parent in (out, *out.parents):
        if parent.exists() and not parent.is_dir():
            raise RunDirError(f"--out: {parent} is a file, not a directory")
    if resume and overwrite:
        raise RunDirError("--resume and --overwrite exclude each other")
    entries = _entries(out)
    if not entries:
        return out
    if not holds_run(out):
        what = f"--out: {out} is not empty ({_names(entries)}) and holds no training run (no config.yml or run.json)"
        if overwrite:
            raise RunDirError(f"{what}: --overwrite replaces a run's own files only and will not touch these; "
                              "choose a new --out, or empty it yourself")
        if resume:
            raise RunDirError(f"{what}: --resume writes into the run's own directory or a new, empty --out")
        raise RunDirError(f"{what}; choose a new or empty --out")
    if not resume and not overwrite:
        raise RunDirError(f"--out: {out} already holds a run ({_names(entries)}); "
                          "continue it with --resume, replace it with --overwrite, or choose a new --out")
    return out


def clear_run(out: Path) -> list[str]:
    """Remove a previous run's own files from ``out`` (:func:`run_files`: model first, manifest last),
    its temporaries, then the folders it created if they are empty now. Anything else stays.

    Returns the folders the run created that are kept (they hold a user's files): the next run's
    manifest names them as its own, so they go once they are empty.
    """
    manifest = read_manifest(out)
    # a run written before manifests existed: its standard folders, still only when empty
    created = RUN_DIRS if manifest is None else manifest["dirs"]
    remove_stale_temporaries(out)
    for p in run_files(out):
        p.unlink(missing_ok=True)
    for tb_run in sorted(out.glob("tb/ppo_*")):  # SB3 makes a new tb/ppo_N per learn(): the run's
        if re.fullmatch(r"ppo_\d+", tb_run.name) and tb_run.is_dir() and not tb_run.is_symlink() \
                and not any(tb_run.iterdir()):
            tb_run.rmdir()
    kept = []
    for name in created:
        d = out / name
        if d.is_dir() and not d.is_symlink() and not any(d.iterdir()):
            d.rmdir()
        elif d.is_dir() and manifest is not None:
            kept.append(name)
    return kept


def remove_stale_temporaries(out: Path) -> None:
    """Remove the temporaries a killed run left (:func:`run_temporaries`; nothing else)."""
    for p in list(run_temporaries(out)):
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


def _evaluations(data: bytes) -> dict[str, np.ndarray]:
    """The arrays of an ``evaluations.npz``, checked to belong together (else a ValueError saying why)."""
    with np.load(io.BytesIO(data)) as ev:
        arrays = {k: np.asarray(ev[k]) for k in ("timesteps", "results", "ep_lengths")}
    n = arrays["timesteps"].shape
    if arrays["timesteps"].size == 0:
        return {k: np.zeros((0,) if k == "timesteps" else (0, 0), dtype=int) for k in arrays}
    if len(n) != 1 or not np.issubdtype(arrays["timesteps"].dtype, np.integer):
        raise ValueError(f"timesteps must be a 1-D integer array, got shape {n} of {arrays['timesteps'].dtype}")
    for k in ("results", "ep_lengths"):
        if arrays[k].ndim != 2 or arrays[k].shape[0] != n[0]:
            raise ValueError(f"{k} must have one row per timestep ({n[0]}), got shape {arrays[k].shape}")
    if not np.all(np.isfinite(arrays["results"])):
        raise ValueError("results holds NaN or infinite rewards")
    return arrays


def eval_history(run_dir: str | Path, up_to: int) -> dict[str, list]:
    """The saved evaluations of a run with timesteps <= ``up_to`` (what a resume continues from).

    An unreadable or inconsistent ``eval/evaluations.npz`` gets one warning naming it
    (:mod:`chatter_gym.records`) and the history restarts empty (the run rewrites the file).
    """
    path = Path(run_dir, "eval", "evaluations.npz")
    arrays = read_record(path, _evaluations, store="run directory",
                         remedy="the evaluation history restarts here", stacklevel=3)
    if arrays is None:
        return {"timesteps": [], "results": [], "ep_lengths": []}
    keep = arrays["timesteps"] <= up_to
    return {k: [x.tolist() for x in a[keep]] for k, a in arrays.items()}
